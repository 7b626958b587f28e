"""The ``town-gym`` command: train, eval, sweep, report, list, drive, render-map, video, demo.

Run ``town-gym COMMAND --help`` for each command's options and examples. A run file that cannot be
read (:class:`~cli.rundir.RunFileError`) ends any command with one line naming the file and what to
do, exit status 1.
"""

from __future__ import annotations

import os
import shutil
import signal
import sys
import threading
import time
from collections.abc import Callable, Collection, Sequence
from pathlib import Path
from typing import Any

import click

from cli import registry, runlock
from cli.checks import comma_list
from cli.rundir import RunDir, RunFileError

CONTEXT = {"help_option_names": ["-h", "--help"], "max_content_width": 100}


#: The optional modules a command may import, each with the extra of pyproject.toml that installs it.
EXTRA_OF_MODULE: dict[str, str] = {
    **dict.fromkeys(
        ("torch", "torchvision", "open_clip", "stable_baselines3", "sb3_contrib", "tensorboard"), "agents"
    ),
    **dict.fromkeys(("scipy", "tqdm", "rich"), "agents"),  # report, progress bars, the sweep board
    "safetensors": "agents",  # weights-only agent files (dreamer_plugin.weights, the model zoo)
    "moviepy": "video",
    "ray": "ray",
}


def missing_extra(e: BaseException | None) -> str | None:
    """The extra whose missing module raised ``e`` or its cause (None: no extra's module is missing).

    Only a missing top-level module counts (Python names the first missing part of a dotted import):
    a submodule missing from an installed package is a bug or a version mismatch, not an extra.
    """
    while e is not None:
        if isinstance(e, ModuleNotFoundError) and e.name:
            return EXTRA_OF_MODULE.get(e.name)
        e = e.__cause__
    return None


def _install_hint(extra: str) -> str:
    return f"pip install 'town-gym[{extra}]'"


class Terminated(BaseException):
    """SIGTERM arrived: raised in the main thread so that locks are released and temporaries removed."""


def _on_sigterm(signum, frame) -> None:
    raise Terminated


class _Group(click.Group):
    """The command group: one line for an unreadable run file or a missing extra; Ctrl-C and SIGTERM.

    Ctrl-C ends a command with one line and exit status 130 (not click's "Aborted!" and 1).
    SIGTERM unwinds the command like Ctrl-C (the run lock is released, so ``run.lock`` names no
    dead holder), then ends the process by SIGTERM, so a parent still sees a process killed by
    that signal (the sweep's retry of a preempted run relies on it).
    """

    def invoke(self, ctx: click.Context):  # noqa: D102
        old = None
        if threading.current_thread() is threading.main_thread():
            old = signal.signal(signal.SIGTERM, _on_sigterm)
        try:
            return super().invoke(ctx)
        except RunFileError as e:
            raise click.ClickException(str(e)) from e
        except ModuleNotFoundError as e:
            extra = missing_extra(e)
            if extra is None:
                raise
            raise click.ClickException(
                f"town-gym {ctx.invoked_subcommand} needs the {extra} extra: {_install_hint(extra)}"
            ) from e
        except KeyboardInterrupt:
            click.echo(
                f"\n{ctx.invoked_subcommand or 'town-gym'}: interrupted by Ctrl-C{_resume_hint(ctx)}",
                err=True,
            )
            raise click.exceptions.Exit(130) from None
        except Terminated:
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            os.kill(os.getpid(), signal.SIGTERM)
            raise click.exceptions.Exit(128 + signal.SIGTERM) from None  # where the signal waits
        finally:
            if old is not None and signal.getsignal(signal.SIGTERM) is _on_sigterm:
                signal.signal(signal.SIGTERM, old)


def _resume_hint(ctx: click.Context) -> str:
    if ctx.invoked_subcommand == "train":
        return "; `town-gym train --resume` continues from the last checkpoint"
    if ctx.invoked_subcommand == "eval":
        return "; nothing of this evaluation was written"
    return ""


def _missing_top(path: Path) -> Path | None:
    """The outermost folder of ``path`` that does not exist yet (None when ``path`` exists)."""
    p, top = Path(path).absolute(), None
    while not p.exists():
        p, top = p.parent, p
    return top


def _remove_empty_dirs(root: Path, top: Path | None) -> None:
    """Remove empty folders below ``root``, then ``root`` and its parents while empty, up to ``top``.

    ``top`` is the outermost folder this command created (:func:`_missing_top`); None keeps ``root``.
    """
    root = Path(root).absolute()
    if root.is_dir():
        for d in sorted((p for p in root.rglob("*") if p.is_dir()), key=lambda p: len(p.parts), reverse=True):
            if not any(d.iterdir()):
                d.rmdir()
    p = root
    while top is not None and p.is_relative_to(top):
        if p.is_dir():
            if any(p.iterdir()):
                break
            p.rmdir()
        if p == top:
            break
        p = p.parent


def _fail(e: BaseException) -> click.ClickException:
    msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
    return click.ClickException(msg)


#: Help of ``--budget``, the run budgets of the algorithm's hyperparameters.
BUDGET_HELP = (
    "Run budget(s) of the algorithm's hyperparameters (`town-gym list`): comma-separated or repeated, "
    "merged left to right (cpu,debug: debug wins where both set a key)."
)


def budget_options(default: str) -> Callable:
    """``--budget`` (repeatable, comma-separated) and its deprecated old name ``--preset`` (hidden)."""

    def decorate(f: Callable) -> Callable:
        f = click.option("--preset", "preset_alias", multiple=True, hidden=True)(f)
        return click.option(
            "--budget", multiple=True, metavar="NAME[,NAME]", help=f"{BUDGET_HELP}  [default: {default}]"
        )(f)

    return decorate


def chosen_budgets(budget: Sequence[str], preset_alias: Sequence[str], default: str) -> str:
    """The budgets given (``"cpu,debug"``), ``default`` when none; ``--preset`` warns once and counts."""
    if preset_alias:
        click.echo("warning: --preset is deprecated; use --budget (it takes the same names)", err=True)
        if budget:
            raise click.UsageError("--preset is the old name of --budget; give --budget only")
        budget = preset_alias
    names = [n for item in budget for n in comma_list(item)]
    if budget and not names:
        raise click.UsageError("--budget is empty; name one or more budgets (see `town-gym list`)")
    return ",".join(names) or default


def _run_path(run_dir: Path | str, root: Path | None = None) -> Path:
    """A run directory argument: a path, or ``zoo:NAME``, copied to its workspace (``root/NAME``)."""
    from cli import zoo

    if not zoo.is_zoo(run_dir):
        return Path(run_dir)
    try:
        return zoo.workspace(str(run_dir), root).root
    except zoo.ZooError as e:
        raise click.UsageError(str(e).splitlines()[0]) from e


@click.group(cls=_Group, context_settings=CONTEXT)
@click.version_option(package_name="town-gym")
def cli() -> None:
    """Zero-shot cross-town driving: train on Town05/Town06, evaluate on held-out Town03/Town04.

    \b
    Examples:
      town-gym list
      town-gym train --algo sem_adv_aux --seed 2 --budget debug --out runs/sem/seed_2
      town-gym eval runs/sem/seed_2
      town-gym sweep --algos dreamer_aug,sem_adv_aux --seeds 2,3,4,5,6 --jobs 2
      town-gym report runs --baseline dreamer_aug --baseline dreamer_dann
    """


# --------------------------------------------------------------------------------------------
# train


def _default_out(algo: str, seed: int) -> Path:
    return Path("runs") / algo / f"seed_{seed}"


def run_train(
    algo: str,
    seed: int,
    *,
    steps: int | None = None,
    budget: str | Sequence[str] = "paper",
    sets: Sequence[str] = (),
    out: Path | None = None,
    device: str = "auto",
    eval_every: int | None = None,
    val_episodes: int | None = None,
    resume: bool = False,
    progress: bool = True,
    overwrite: bool = False,
    echo: Callable[[str], None] = click.echo,
    given: Collection[str] | None = None,
) -> RunDir:
    """Resolve, create and train one run (the body of ``town-gym train``).

    The keyword arguments are the options of ``town-gym train`` with its defaults (``None``: the
    budget's value; ``out=None``: ``runs/ALGO/seed_N``; ``budget``: one or several, comma-separated).
    ``given`` names the options the user gave (``None``: those that differ from these defaults);
    with ``resume`` only ``steps`` may differ from the run's ``config.yaml`` (:func:`_resume_options`).
    """
    from cli import protocol

    out = Path(out) if out else _default_out(algo, seed)
    rd = RunDir(out)
    if resume and not rd.config.is_file():
        what = "no config.yaml" if out.is_dir() else "no such directory"
        raise click.UsageError(f"{out} holds no run to resume ({what}); drop --resume to start a new run")
    cfg = None
    if not resume:
        if rd.config.is_file() and not overwrite:
            raise click.UsageError(f"{out} already holds a run; pass --resume to continue it or --overwrite")
        if overwrite:
            try:
                rd.check_replaceable()
            except ValueError as e:
                raise click.UsageError(str(e)) from e
        try:
            if algo == registry.FOLLOWER:
                cfg = protocol.follower_config(seed, sets)
            else:
                cfg = protocol.make_run_config(
                    algo, seed, budget, steps, eval_every, val_episodes, device, sets
                )
        except (registry.RegistryError, protocol.ConfigError, ValueError, TypeError) as e:
            raise click.UsageError(str(e).splitlines()[0]) from e
    top = _missing_top(out)
    with _lock(out):  # held until training ends: one writer per run directory
        note = rd.recover_replaced()  # an --overwrite killed before the new run's first checkpoint
        if note:
            echo(note)
        if resume:
            cfg_d = rd.read_config()
            if cfg_d["algo"] != algo or int(cfg_d["seed"]) != int(seed):
                raise click.UsageError(
                    f"{out} holds {cfg_d['algo']} seed {cfg_d['seed']}, not {algo} seed {seed}"
                )
            if cfg_d["algo"] != registry.FOLLOWER:
                protocol.read_config(rd)  # every key checked before anything changes
            _resume_options(
                rd,
                cfg_d,
                given,
                budget=budget if isinstance(budget, str) else ",".join(budget),
                sets=sets,
                device=device,
                eval_every=eval_every,
                val_episodes=val_episodes,
            )
            budget_same = steps is None or int(steps) == int(cfg_d["steps"])
            if cfg_d["algo"] == registry.FOLLOWER or (budget_same and rd.reached("trained")):
                if cfg_d["algo"] != registry.FOLLOWER and not rd.selected_checkpoint()[0].is_file():
                    protocol.reselect(rd, echo)  # the selected checkpoint was deleted
                else:
                    echo(f"{out}: already trained (selection.json final); nothing to do")
                return rd
            if not budget_same:
                _change_budget(rd, cfg_d, int(steps), echo)
            created = False
        else:
            if rd.config.is_file() and not overwrite:  # written by another process since the check above
                raise click.UsageError(
                    f"{out} already holds a run; pass --resume to continue it or --overwrite"
                )
            try:
                protocol.prepare_run_dir(out, cfg, overwrite=overwrite)
            except ValueError as e:  # another process changed the folder since the check above
                raise click.UsageError(str(e).splitlines()[0]) from e
            created = top is not None
            if algo == registry.FOLLOWER:
                rd.set_status("trained", steps=0)
                rd.discard_replaced()
                echo(f"{out}: privileged route follower (no training); evaluate with `town-gym eval {out}`")
                return rd
            echo(
                f"{out}: {algo} seed {seed}, budget {cfg.budget}, {cfg.steps} steps, policy {cfg.policy}, "
                f"validation every {cfg.eval_every} steps on {cfg.val_episodes} source-town episodes"
            )
        t0 = time.time()
        try:
            sel = protocol.train(rd, progress_bar=progress, echo=echo)
        except BaseException as e:
            if not resume and not rd.checkpoint_steps():
                if rd.replaced.is_dir():
                    rd.restore_replaced()  # --overwrite failed before its first checkpoint: old run back
                elif created:
                    shutil.rmtree(out, ignore_errors=True)  # the lock's file too: nothing of the run is left
                    _remove_empty_dirs(out, top)
                else:  # a folder that was there before: only the run's own files go
                    rd.remove_own_entries()
            if isinstance(e, (RunFileError, click.ClickException)) or not isinstance(e, Exception):
                raise
            raise _fail(e) from e
    echo(
        f"trained in {time.time() - t0:.0f} s; selected step {sel['selected_step']} "
        f"(source success {sel['success_pct']:.1f}%), checkpoint {out / sel['checkpoint']}"
    )
    return rd


def _resume_options(rd: RunDir, cfg: dict, given: Collection[str] | None, **options) -> None:
    """Refuse options of ``train --resume`` that differ from the run's ``config.yaml``, naming them.

    A resumed run goes on as its ``config.yaml`` says; only ``--steps`` may change it (to train
    longer, :func:`_change_budget`). Options not ``given`` are left out (``given`` None: every
    option that differs from :func:`run_train`'s default counts as given).
    """
    defaults = {"budget": "paper", "sets": (), "device": "auto", "eval_every": None, "val_episodes": None}
    differ = []
    for name, value in options.items():
        if (given is None and value == defaults[name]) or (given is not None and name not in given):
            continue
        flag = "--" + name.replace("_", "-")
        recorded = (
            cfg.get(name, cfg.get("preset")) if name == "budget" else cfg.get(name)
        )  # preset: older runs
        if name == "sets":
            differ += [f"--set {s}" for s in value if not _set_matches(cfg, s)]
        elif value != recorded:
            differ.append(f"{flag} {value} (config.yaml: {recorded})")
    if differ:
        raise click.UsageError(
            f"--resume continues {rd.root} as its config.yaml says, and these options differ from it: "
            f"{', '.join(differ)}; drop them (--steps alone may change the budget) or start a new run"
        )


def _set_matches(cfg: dict, item: str) -> bool:
    """Whether ``--set KEY=VALUE`` restates what ``config.yaml`` already records (``env.max_steps=60``)."""
    import yaml

    key, sep, raw = item.partition("=")
    if not sep:
        return False
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError:
        return False
    node: Any = cfg
    for part in key.strip().split("."):
        if not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return node == value


def _change_budget(rd: RunDir, cfg: dict, steps: int, echo: Callable[[str], None]) -> None:
    """``train --resume --steps N``: set the run's budget to N (at least its latest checkpoint's step)."""
    from cli.rundir import atomic_write_yaml

    done = max(rd.checkpoint_steps(), default=0)
    if steps < max(done, 1):
        raise click.UsageError(
            f"--steps {steps} is below what {rd.root} has trained (step {done}); give more to train longer"
        )
    atomic_write_yaml(rd.config, {**cfg, "steps": steps})
    if rd.reached("trained"):
        rd.set_status("training", from_step=done)  # the final selection is no longer final
    echo(f"{rd.root}: budget {cfg['steps']} -> {steps} steps (config.yaml updated)")


def _lock(root: Path) -> runlock.DirLock:
    """Take the writer lock of run directory ``root``, or fail with a one-line error naming the holder."""
    try:
        return runlock.run_lock(root).acquire()
    except (runlock.LockedError, OSError) as e:
        raise _fail(e) from e


@cli.command(context_settings=CONTEXT)
@click.option("--algo", required=True, help="Registry name (see `town-gym list`), or `follower`.")
@click.option("--seed", type=int, default=2, show_default=True, help="Training seed (paper: 2 3 4 5 6).")
@click.option("--steps", type=int, default=None, help="Environment steps to train [the budget's].")
@budget_options("paper")
@click.option(
    "--set",
    "sets",
    multiple=True,
    metavar="KEY=VALUE",
    help="Override: algo.<kwarg>, env.<kwarg>, steps, eval_every, val_episodes, n_envs. Repeatable.",
)
@click.option(
    "--out", type=click.Path(path_type=Path), default=None, help="Run directory [runs/ALGO/seed_N]."
)
@click.option("--device", default="auto", show_default=True, help="torch device (auto: CUDA when present).")
@click.option(
    "--eval-every", type=int, default=None, help="Env steps between validations [budget's; paper 10000]."
)
@click.option(
    "--val-episodes", type=int, default=None, help="Source-town validation episodes [budget's; paper 20]."
)
@click.option(
    "--resume",
    is_flag=True,
    help="Continue a run directory from its latest checkpoint, as its config.yaml says; with --steps, "
    "to that budget (train longer).",
)
@click.option(
    "--overwrite",
    is_flag=True,
    help="Replace the run in --out (only its own files; the old run is kept until the new one's first "
    "checkpoint). Refuses a folder that is not a run or holds other runs.",
)
@click.option("--progress/--no-progress", default=True, show_default=True, help="Progress bar with ETA.")
def train(**options):
    """Train on the source towns with periodic source-town validation and checkpoint selection.

    Every --eval-every steps the model is saved and driven on --val-episodes fixed Town05/Town06
    episodes; the checkpoint with the best success (ties: fewer collisions/km) is selected.
    Held-out towns are never used.

    \b
    Examples:
      town-gym train --algo ppo --seed 2 --budget debug
      town-gym train --algo sem_adv_aux --seed 3 --budget paper --device cuda
      town-gym train --algo dreamer_std --budget cpu_camera,debug
      town-gym train --algo ppo --set algo.learning_rate=1e-4 --set env.observation=state
      town-gym train --algo ppo --seed 2 --resume
    """
    ctx = click.get_current_context()
    given = {k for k in options if ctx.get_parameter_source(k) is not click.core.ParameterSource.DEFAULT}
    if "preset_alias" in given:
        given.add("budget")
    options["budget"] = chosen_budgets(options["budget"], options.pop("preset_alias"), "paper")
    run_train(**options, given=given)  # the options are run_train's arguments, name for name


# --------------------------------------------------------------------------------------------
# eval


def run_eval(
    run_dir, towns, episodes, device="auto", progress=True, echo=click.echo, deterministic=False, sets=()
):
    """Body of ``town-gym eval``.

    ``deterministic``: the policy's mode instead of sampled actions; ``sets``: ``env.<key>=value``
    items, a held-out shift evaluated into ``eval/shift_<label>/``.
    """
    rd = RunDir(Path(run_dir))
    if not rd.config.is_file():
        raise click.UsageError(
            f"{run_dir} is not a run directory (no config.yaml); create one with `town-gym train`"
        )
    with _lock(rd.root):  # held until the evaluation files are written
        return _eval_locked(rd, towns, episodes, device, progress, echo, deterministic, sets)


def _eval_locked(rd, towns, episodes, device, progress, echo, deterministic, sets):
    from cli import evaluation

    if not rd.reached("trained"):
        raise click.UsageError(
            f"{rd.root} has not finished training; continue it with `town-gym train --resume`"
        )
    from cli import protocol

    try:  # every check before the progress bar appears
        towns = evaluation.eval_towns(towns)
        protocol.check_device(device)
        shift = protocol.apply_env_sets({}, sets, "`town-gym eval --set`")
        evaluation.shifted_env(rd.read_config(), shift)
    except RunFileError:
        raise  # not a usage error: the group prints it as one line
    except ValueError as e:
        raise click.UsageError(str(e).splitlines()[0]) from e
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=episodes * len(towns), desc="eval", unit="ep", leave=False)
    try:
        aggs = evaluation.evaluate_run(
            rd.root,
            towns,
            episodes,
            device=device,
            progress=None if bar is None else (lambda t, i, n: bar.update(1)),
            deterministic=deterministic,
            shift=shift,
        )
    except RunFileError:
        raise  # not a usage error: the group prints it as one line
    except (ValueError, FileNotFoundError) as e:
        raise click.UsageError(str(e).splitlines()[0]) from e
    finally:
        if bar is not None:
            bar.close()
    folder = evaluation.eval_folder(rd.root, shift)
    echo(f"setting: {evaluation.recorded_setting(rd.root, folder)}")
    for town, a in aggs.items():
        echo(
            f"{town}: success {a['success_pct']:.1f}% ({a['successes']}/{a['episodes']}), "
            f"distance {a['distance_km']:.2f} km, collisions/km {a['collisions_per_km']:.2f}, "
            f"lane inv./100 m {a['lane_invasions_per_100m']:.2f}, speed {a['mean_speed_kmh']:.1f} km/h"
        )
    echo(f"wrote {folder / rd.episodes_csv.name} and {folder / rd.aggregates_json.name}")
    return aggs


@cli.command("eval", context_settings=CONTEXT)
@click.argument("run_dir", metavar="RUN_DIR|zoo:NAME", type=click.Path(path_type=Path))
@click.option("--towns", default=None, help="Comma-separated held-out towns [Town03,Town04].")
@click.option("--episodes", type=int, default=60, show_default=True, help="Episodes per town (paper: 60).")
@click.option("--device", default="auto", show_default=True)
@click.option("--progress/--no-progress", default=True, show_default=True)
@click.option(
    "--deterministic",
    is_flag=True,
    help="Act with the policy's mode instead of sampling actions from it (seeded per episode).",
)
@click.option(
    "--set",
    "sets",
    multiple=True,
    metavar="env.KEY=VALUE",
    help="Held-out shift: evaluate with this env setting changed (into eval/shift_KEY=VALUE/). Repeatable.",
)
def eval_cmd(run_dir, towns, episodes, device, progress, deterministic, sets):
    """Evaluate a run's selected checkpoint on the held-out towns.

    Each town gets --episodes closed-loop episodes with routes drawn uniformly by a fixed
    evaluation seed (the same list for every run). Each episode's seed draws its start-pose
    perturbation (the run's env start noise) and seeds the policy, whose actions are sampled as
    DreamerV3 does when it acts; the same seed gives the same episodes. Writes eval/episodes.csv,
    eval/aggregates.json and eval/meta.json (which records the setting).

    A held-out shift (--set env.KEY=VALUE, e.g. env.weather=fog) evaluates the same checkpoint
    with that env setting changed, into eval/shift_KEY=VALUE/ beside the clean evaluation;
    `town-gym report` groups the results by shift.

    zoo:NAME evaluates a shipped agent (`town-gym zoo`) in its copy runs/zoo/NAME; its card's
    numbers come back with the card's --episodes.

    \b
    Examples:
      town-gym eval runs/ppo/seed_2
      town-gym eval zoo:ppo_state_carla --episodes 10
      town-gym eval runs/ppo/seed_2 --towns Town03 --episodes 10
      town-gym eval runs/ppo/seed_2 --deterministic
      town-gym eval runs/ppo/seed_2 --set env.start_lateral_noise=0.7
      town-gym train --algo follower --out runs/follower/seed_0 && town-gym eval runs/follower/seed_0
    """
    if episodes < 1:
        raise click.UsageError("--episodes must be at least 1")
    run_dir = _run_path(run_dir)
    run_eval(run_dir, comma_list(towns), episodes, device, progress, deterministic=deterministic, sets=sets)


# --------------------------------------------------------------------------------------------
# sweep


@cli.command(context_settings=CONTEXT)
@click.option("--algos", default=None, help="Comma-separated algorithm names (required unless --status).")
@click.option("--seeds", default="2,3,4,5,6", show_default=True, help="Comma-separated training seeds.")
@budget_options("paper")
@click.option("--steps", type=int, default=None, help="Environment steps to train [the budget's].")
@click.option("--set", "sets", multiple=True, metavar="KEY=VALUE", help="Passed to every `train`.")
@click.option("--out", type=click.Path(path_type=Path), default=Path("runs"), show_default=True)
@click.option("--device", default="auto", show_default=True)
@click.option("--towns", default=None, help="Held-out towns to evaluate [Town03,Town04].")
@click.option("--episodes", type=int, default=60, show_default=True, help="Evaluation episodes per town.")
@click.option(
    "--backend",
    type=click.Choice(["local", "ray"]),
    default="local",
    show_default=True,
    help="local: processes on this machine; ray: one Ray task per run on a cluster.",
)
@click.option("--jobs", type=int, default=None, help="local: runs at a time [1].")
@click.option(
    "--address", default=None, help="ray: cluster address, auto, HOST:PORT, ray://HOST:10001 or local [auto]."
)
@click.option(
    "--gpus-per-run", type=float, default=None, help="ray: GPUs each run reserves; 0.5 shares one [0]."
)
@click.option("--cpus-per-run", type=float, default=None, help="ray: CPUs each run reserves [1].")
@click.option(
    "--max-retries", type=int, default=None, help="ray: retries of a run whose worker or node dies [3]."
)
@click.option(
    "--refresh", type=float, default=5.0, show_default=True, help="Seconds between progress updates."
)
@click.option(
    "--status",
    "status_dir",
    type=click.Path(path_type=Path),
    default=None,
    help="Print the progress table of the sweep writing into this folder (any node) and exit.",
)
def sweep(status_dir, preset_alias, **options):
    """Train and evaluate every (algorithm, seed) run, locally or on a Ray cluster; resumable.

    Runs go to OUT/ALGO/seed_N, logs to OUT/sweep_logs/, the live progress table to
    OUT/sweep_status.json. A finished run is skipped, a trained one only evaluated, a broken one
    resumed from its last checkpoint. Ctrl-C or SIGTERM stops every run of the sweep; rerun the
    same command to continue. On Ray, OUT must be on storage every node mounts at the same path.

    \b
    Examples:
      town-gym sweep --algos dreamer_aug,dreamer_dann,sem_adv_aux --seeds 2,3,4,5,6 --jobs 2
      town-gym sweep --algos ppo,a2c --seeds 2,3 --budget debug --episodes 6 --out runs/smoke
      town-gym sweep --backend ray --address auto --gpus-per-run 0.5 --cpus-per-run 4 \\
          --algos sem_adv_aux --seeds 2,3,4,5,6 --out /mnt/shared/runs
      town-gym sweep --status /mnt/shared/runs
    """
    from cli import sweep as sweepmod

    if status_dir is not None:
        try:
            click.echo(sweepmod.describe_status(sweepmod.read_status(status_dir)))
        except (FileNotFoundError, ValueError, KeyError, TypeError) as e:
            raise _fail(e) from e
        return
    options["budget"] = chosen_budgets(options["budget"], preset_alias, "paper")
    try:
        spec, plan = sweepmod.plan_sweep(**options)  # the options are its arguments, name for name
        results = sweepmod.run_sweep(spec, plan, options["refresh"], click.echo, live=sys.stdout.isatty())
    except sweepmod.SweepUsageError as e:
        raise click.UsageError(str(e)) from e
    except sweepmod.SweepNotStarted as e:  # no cluster, or another sweep holds OUT
        raise _fail(e) from e
    except sweepmod.SweepInterrupted as e:  # Ctrl-C or SIGTERM, while connecting or running
        click.echo(str(e), err=True)
        raise click.exceptions.Exit(128 + e.signum) from e
    for r in results:
        click.echo(r.message)
    if not all(r.ok for r in results):
        raise click.ClickException("some runs failed; rerun the same sweep to resume them")
    click.echo(f"all {len(results)} runs evaluated; next: town-gym report {options['out']}")


# --------------------------------------------------------------------------------------------
# report


@cli.command(context_settings=CONTEXT)
@click.argument("runs_dir", metavar="RUNS_DIR|zoo:NAME", type=click.Path(path_type=Path))
@click.option(
    "--baseline", "baselines", multiple=True, help="Baseline algorithm for seed-paired tests. Repeatable."
)
@click.option("--out", type=click.Path(path_type=Path), default=None, help="Output folder [RUNS_DIR/report].")
def report(runs_dir, baselines, out):
    """Build the paper's held-out tables from evaluated run directories (Markdown, CSV, PNG).

    zoo:NAME reports a shipped agent's evaluation (its card's, or the last `town-gym eval zoo:NAME`).

    \b
    Examples:
      town-gym report runs
      town-gym report runs --baseline dreamer_aug --baseline dreamer_dann --out paper_tables
      town-gym report zoo:ppo_state_carla
    """
    from cli.report import build_report

    runs_dir = _run_path(runs_dir)
    try:
        files = build_report(runs_dir, out, baselines)
    except (FileNotFoundError, KeyError, ValueError) as e:
        raise click.UsageError(str(e).strip("'\"").splitlines()[0]) from e
    for w in files.warnings:
        click.echo(f"warning: {w}", err=True)
    click.echo(f"report: {files.markdown}")
    click.echo("tables: " + ", ".join(str(p) for p in files.csv))
    click.echo("figures: " + ", ".join(str(p) for p in files.png))


# --------------------------------------------------------------------------------------------
# list


MAP_OPTION = click.option(
    "--map",
    "map_name",
    type=click.Choice(["carla", "builtin"]),
    default="carla",
    show_default=True,
    help="Which towns Town03-06 name: CARLA's real towns or the hand-built look-alikes (env.map).",
)


@cli.command("list", context_settings=CONTEXT)
@click.option(
    "--routes", "route_details", is_flag=True, help="Also build the towns; show route lengths and tags."
)
@MAP_OPTION
def list_cmd(route_details, map_name):
    """Show algorithms (with budgets), environments, observations, towns and routes.

    \b
    Examples:
      town-gym list
      town-gym list --routes
      town-gym list --routes --map builtin
    """
    import gymnasium as gym

    from cli import environment

    click.echo("Algorithms (--algo):")
    known = registry.algorithms()
    for name, spec in known.items():
        try:
            spec.load()
            has_file = spec.hyperparams_file.is_file()
            pres = ", ".join(registry.budgets(name)) if has_file else "(class defaults)"
            seen = f"input: {registry.describe_input(name)}" if has_file else "input: camera (env default)"
            ac = f", actor-critic on {spec.ac_input}" if spec.ac_input != "other" else ""
            click.echo(f"  {name:22s} {spec.display:30s} {seen}{ac}")
            click.echo(f"  {'':22s} budgets: {pres}  [{spec.source}]")
        except registry.RegistryError as e:
            extra = missing_extra(e)
            why = f"needs the {extra} extra: {_install_hint(extra)}" if extra else str(e).splitlines()[0]
            click.echo(f"  {name:22s} unavailable: {why}")
    click.echo(f"  {registry.FOLLOWER:22s} {registry.DISPLAY_NAMES[registry.FOLLOWER]:30s} (evaluation only)")
    import town_gym  # noqa: F401

    click.echo("Environments:")
    for env_id in sorted(k for k in gym.registry if k.startswith("TownGym/")):
        click.echo(f"  {env_id}")
    from town_gym.views.observations import OBSERVATION_TYPES

    click.echo("Observations (--set env.observation=NAME): " + ", ".join(sorted(OBSERVATION_TYPES)))
    what = "CARLA's real towns" if map_name == "carla" else "the hand-built look-alikes"
    click.echo(f"Towns and routes (map {map_name}: {what}; --set env.map=NAME):")
    from town_gym.towns import get_town

    for t in environment.all_towns():
        role = "source" if t in environment.source_towns() else "held-out"
        click.echo(f"  {t} ({role}): {', '.join(environment.routes(t))}")
        if route_details:
            _echo_routes(get_town(environment.map_town(t, map_name)))
    extra = [t for t in environment.real_towns() if t.removeprefix("Carla") not in environment.all_towns()]
    click.echo(f"  {', '.join(extra)} (real towns outside the protocol: drive, render-map, gym ids)")
    if route_details:
        for t in extra:
            click.echo(f"  {t}:")
            _echo_routes(get_town(t))


def _echo_routes(town) -> None:
    for name, r in sorted(town.routes.items()):
        click.echo(f"    {name}: {r.length:6.1f} m  {', '.join(r.tags)}")


# --------------------------------------------------------------------------------------------
# zoo


@cli.group("zoo", cls=_Group, invoke_without_command=True, context_settings=CONTEXT)
@click.option("--json", "as_json", is_flag=True, help="Print a JSON list, one object per agent.")
@click.pass_context
def zoo_cmd(ctx, as_json):
    """The trained agents that ship with town-gym (zoo:NAME works wherever a run directory does).

    Each agent has a card (cli/zoo/agents/NAME/card.md): its config, training command, commit,
    learning curve and held-out table. Its weights are data only (safetensors), sha256-checked
    at every load.

    \b
    Examples:
      town-gym zoo
      town-gym zoo --json
      town-gym eval zoo:ppo_state_carla --episodes 60
      town-gym drive --agent zoo:dreamer_std_state_carla --town Town04 --route R1
      town-gym zoo export runs/cam_std_s2 --name dreamer_std_camera_carla --commit SHA --command "..."
    """
    if ctx.invoked_subcommand is not None:
        return
    import json

    from cli import zoo
    from cli.zoo_export import describe

    found = zoo.entries()
    if as_json:
        click.echo(json.dumps([e.listing() for e in found], indent=2))
    else:
        for line in describe(found):
            click.echo(line)


@zoo_cmd.command("export", context_settings=CONTEXT)
@click.argument("run_dir", type=click.Path(path_type=Path))
@click.option("--name", required=True, help="The agent's zoo name (zoo:NAME).")
@click.option("--commit", required=True, help="The code commit the run was trained from.")
@click.option("--command", "train_command", required=True, help="The exact `town-gym train` command.")
@click.option("--overwrite", is_flag=True, help="Replace a zoo agent of that name.")
@click.option(
    "--dest", type=click.Path(path_type=Path), default=None, help="Zoo folder [the package's cli/zoo/agents]."
)
def zoo_export(run_dir, name, commit, train_command, overwrite, dest):
    """Add an evaluated run's selected checkpoint to the zoo, with its card.

    Writes the weights (safetensors, weights only), checks them by reading them back, and
    writes the card (config, command, commit, curve, held-out table from RUN_DIR/eval). Run
    `town-gym eval RUN_DIR` first (60 episodes per town is the protocol's).

    \b
    Example:
      town-gym zoo export runs/cam_std_s2 --name dreamer_std_camera_carla --commit 8b7431f \\
          --command "town-gym train --algo dreamer_std --budget cpu_camera --seed 2 --set env.map=carla"
    """
    from cli import zoo
    from cli.zoo_export import export_run

    try:
        entry = export_run(run_dir, name, commit, train_command, dest, overwrite, click.echo)
    except (zoo.ZooError, FileNotFoundError) as e:
        raise click.UsageError(str(e).splitlines()[0]) from e
    held = ", ".join(f"{t} {v:.1f}%" for t, v in entry.card["heldout_success_pct"].items())
    size = entry.card["size_bytes"]
    click.echo(f"zoo:{entry.name}: {entry.weights} ({size:,} bytes, sha256 {entry.sha256})")
    click.echo(f"  source {entry.card['source_success_pct']:.1f}%, held-out {held}")
    click.echo(f"  card {entry.folder / zoo.CARD_MD}")


# --------------------------------------------------------------------------------------------
# drive, render-map, video


@cli.command(context_settings=CONTEXT)
@click.option("--town", default="Town03", show_default=True)
@click.option("--route", default="R0", show_default=True)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option(
    "--max-steps", type=int, default=None, help="Stop after this many steps (default: episode end)."
)
@click.option("--fps", type=int, default=20, show_default=True, help="Frames per second (20 = real time).")
@MAP_OPTION
@click.option(
    "--agent",
    metavar="zoo:NAME|RUN_DIR",
    default=None,
    help="Let a trained agent drive instead of the keyboard (`town-gym zoo` lists the shipped ones).",
)
@click.pass_context
def drive(ctx, town, route, seed, max_steps, fps, map_name, agent):
    """Drive a route with the keyboard in a pygame window, or watch a trained agent drive it.

    \b
    Keys: Up throttle, Down brake, Left/Right steer (hold for more), R reset, Esc quit.
    The 147-action table maps each key state to the nearest (steer, throttle, brake) action.
    TOWN is Town03-06 (on --map) or one of CARLA's CarlaTown01-07.
    With --agent the agent drives instead, in its own env settings (its map and observation;
    --map does not apply); TOWN is then Town03-06. R restarts, Esc quits.

    \b
    Examples:
      town-gym drive --town Town03 --route R2
      town-gym drive --town Town05 --route R0 --fps 10 --map builtin
      town-gym drive --town CarlaTown01 --route R3
      town-gym drive --agent zoo:ppo_state_carla --town Town04 --route R2
    """
    from cli import environment
    from cli.drive import agent_drive, keyboard_drive

    try:
        environment.map_town(town, map_name)
        environment.check_route(town, route)
    except ValueError as e:
        raise click.UsageError(str(e)) from e
    rd = None
    if agent is not None:
        if ctx.get_parameter_source("map_name") == click.core.ParameterSource.COMMANDLINE:
            raise click.UsageError("--map does not apply with --agent: the agent drives in its own env's map")
        if town not in environment.all_towns():
            raise click.UsageError(f"--agent drives in the towns {', '.join(environment.all_towns())}")
        rd = RunDir(_run_path(agent))
        if not rd.config.is_file():
            raise click.UsageError(f"--agent {agent} is not a run directory (no config.yaml) nor zoo:NAME")
    try:
        if rd is None:
            keyboard_drive(town, route, seed, max_steps, fps, click.echo, map_name)
        else:
            agent_drive(rd, town, route, seed, max_steps, fps, click.echo)
    except RunFileError:
        raise
    except (ValueError, FileNotFoundError) as e:
        raise click.UsageError(str(e).splitlines()[0]) from e
    except (RuntimeError, ImportError) as e:
        raise _fail(e) from e


@cli.command("render-map", context_settings=CONTEXT)
@click.option("--towns", default=None, help="Comma-separated towns: Town03-06, CarlaTown01-07 [Town03-06].")
@click.option("--out", type=click.Path(path_type=Path), default=Path("runs/maps"), show_default=True)
@MAP_OPTION
def render_map(towns, out, map_name):
    """Write a PNG map of each town with its six routes overlaid (OUT/<town>.png).

    The file is named by the town drawn: Town03 on the default map writes CarlaTown03.png,
    on --map builtin Town03.png.

    \b
    Examples:
      town-gym render-map
      town-gym render-map --towns Town03 --out maps
      town-gym render-map --towns CarlaTown01,CarlaTown07
      town-gym render-map --map builtin
    """
    from cli import environment

    town_list = []
    for t in comma_list(towns) or list(environment.all_towns()):
        try:
            town_list.append(environment.map_town(t, map_name))
        except ValueError as e:
            raise click.UsageError(str(e)) from e
    from cli.drive import render_maps

    try:
        paths = render_maps(town_list, Path(out))
    except (RuntimeError, ImportError) as e:
        raise _fail(e) from e
    for p in paths:
        click.echo(f"wrote {p}")


@cli.command(context_settings=CONTEXT)
@click.argument("run_dir", metavar="RUN_DIR|zoo:NAME", type=click.Path(path_type=Path))
@click.option("--town", default="Town03", show_default=True)
@click.option("--route", default=None, help="Route (default: the first evaluation episode's route).")
@click.option("--episodes", type=int, default=1, show_default=True)
@click.option("--out", type=click.Path(path_type=Path), default=None, help="Folder [RUN_DIR/videos].")
@click.option("--progress/--no-progress", default=True, show_default=True, help="Progress bar (frames).")
def video(run_dir, town, route, episodes, out, progress):
    """Record MP4s of the selected checkpoint driving held-out episodes (gymnasium RecordVideo).

    \b
    Examples:
      town-gym video runs/ppo/seed_2
      town-gym video runs/ppo/seed_2 --town Town04 --route R1 --episodes 2
      town-gym video zoo:ppo_state_carla --town Town04
    """
    from cli.drive import record_video

    rd = RunDir(_run_path(run_dir))
    if not rd.config.is_file():
        raise click.UsageError(f"{run_dir} is not a run directory (no config.yaml)")
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(desc="video", unit="frame", leave=False)

    def on_frame(episode: int, total: int, frame: int) -> None:
        bar.set_description_str(f"video: episode {episode + 1}/{total}", refresh=False)
        bar.update(1)

    try:
        folder = Path(out) if out else rd.videos_dir
        with _lock(rd.root):  # not while train or eval writes the run
            paths = record_video(rd, town, route, episodes, folder, None if bar is None else on_frame)
    except RunFileError:
        raise
    except (ValueError, FileNotFoundError) as e:
        raise click.UsageError(str(e).splitlines()[0]) from e
    except (RuntimeError, ImportError) as e:
        raise _fail(e) from e
    finally:
        if bar is not None:
            bar.close()
    for p in paths:
        click.echo(f"wrote {p}")


# --------------------------------------------------------------------------------------------
# demo (the README's main job)


@cli.command(context_settings=CONTEXT)
@click.option("--out", type=click.Path(path_type=Path), default=None, help="Output folder [runs/demo].")
@click.option(
    "--agent",
    metavar="zoo:NAME",
    default=None,
    help="The shipped agent to show [the best in `town-gym zoo`: camera agents first, once one"
    " completes held-out routes].",
)
@click.option(
    "--train", is_flag=True, help="Instead: train ALGO on BUDGET for minutes first [out: runs/demo_train]."
)
@click.option("--algo", default=None, help="--train: the algorithm [sem_adv_aux].")
@budget_options("demo (with --train)")
@click.option("--seeds", default=None, help="--train: comma-separated training seeds [2].")
@click.option("--episodes", type=int, default=10, show_default=True, help="Held-out episodes per town.")
@click.option(
    "--video-seconds", type=float, default=12.0, show_default=True, help="Seconds of each town's GIF."
)
@click.option("--progress/--no-progress", default=True, show_default=True)
def demo(out, agent, train, algo, budget, preset_alias, seeds, episodes, video_seconds, progress):
    """The main job: a shipped agent drives the held-out Town03 and Town04 beside the route follower.

    Evaluates the agent (`town-gym zoo`; the best one by default) for --episodes per held-out
    town, and the privileged route follower in the same env settings as an upper bound; writes
    the report and one video per town (MP4, and a GIF of its first --video-seconds) of the
    agent's first successful evaluation episode there (the first episode when none succeeded).

    --train keeps the short end-to-end run instead: train ALGO on BUDGET on the source towns,
    then evaluate it the same way (the demo budget shows the protocol; it does not learn to drive).

    \b
    Examples:
      town-gym demo
      town-gym demo --agent zoo:ppo_state_carla --episodes 20
      town-gym demo --train
      town-gym demo --train --algo ppo --budget debug --out runs/demo_ppo
    """
    from cli import protocol

    if episodes < 1:
        raise click.UsageError("--episodes must be at least 1")
    if train:
        if agent is not None:
            raise click.UsageError("--agent shows a shipped agent; --train trains one: pass one of them")
        budget = chosen_budgets(budget, preset_alias, "demo")
        algo, seeds = algo or "sem_adv_aux", seeds or "2"
        out = Path(out) if out else Path("runs/demo_train")
        try:  # every check before anything is written
            seed_ints = [int(s) for s in comma_list(seeds)]
        except ValueError as e:
            raise click.UsageError(f"--seeds must be comma-separated integers, got {seeds!r}") from e
        if not seed_ints:
            raise click.UsageError("--seeds needs at least one seed")
        try:
            for s in seed_ints if algo != registry.FOLLOWER else ():
                protocol.make_run_config(algo, s, budget)
        except (registry.RegistryError, ValueError, TypeError) as e:
            raise click.UsageError(str(e).splitlines()[0]) from e
    else:
        from cli import zoo

        given = [
            k for k, v in (("--algo", algo), ("--budget", budget or preset_alias), ("--seeds", seeds)) if v
        ]
        if given:
            raise click.UsageError(f"{given[0]} is an option of --train (the demo shows a shipped agent)")
        out = Path(out) if out else Path("runs/demo")
        try:
            entry = zoo.get(agent) if agent is not None else zoo.best()
        except zoo.ZooError as e:
            raise click.UsageError(str(e).splitlines()[0]) from e
    top = _missing_top(out)
    t0 = time.time()
    videos: list[Path] = []
    try:
        if train:
            files = _demo_runs(out, algo, budget, seed_ints, episodes, progress)
        else:
            files, videos = _demo_zoo(out, entry, episodes, video_seconds, progress)
    except BaseException:
        _remove_empty_dirs(out, top)  # trained runs stay (a rerun resumes them), empty folders go
        raise
    import csv

    for w in files.warnings:
        click.echo(f"warning: {w}", err=True)
    click.echo("held-out success [%], mean [95% t-interval] across seeds (one seed: no interval):")
    with open(out / "report" / "success_ci.csv") as f:
        for row in csv.DictReader(f):
            lo, hi = float(row["ci_low_clipped"]), float(row["ci_high_clipped"])
            ci = "" if lo != lo else f" [{lo:.1f}, {hi:.1f}]"  # nan: a single seed has no interval
            click.echo(f"  {row['town']}  {row['method']:30s} {float(row['mean']):5.1f}{ci}")
    click.echo(f"demo finished in {time.time() - t0:.0f} s")
    if train and budget == "demo":
        click.echo("(the demo budget trains for minutes: it shows the protocol end to end, it does not")
        click.echo(" learn to drive; learning budgets and figures: docs/cli.md, section 'Learning sanity')")
    if not train:
        card = entry.card
        click.echo(
            f"agent: zoo:{entry.name} ({card['display']}, {card['observation']} observation, "
            f"map {card['map']}; card: {entry.folder / zoo.CARD_MD})"
        )
        if card["observation"] != "camera":
            cameras = [e for e in zoo.entries() if e.card["observation"] == "camera"]
            if cameras:
                cam = zoo.best(cameras).name
                click.echo(
                    " it reads the privileged state vector: no shipped camera agent completes a"
                    f" held-out route yet (`town-gym demo --agent zoo:{cam}` shows one)"
                )
            else:
                click.echo(" it reads the privileged state vector: no camera agent ships yet")
    click.echo(f"report (Markdown): {files.markdown}")
    click.echo("tables (CSV): " + ", ".join(str(p) for p in files.csv))
    click.echo("figures (PNG): " + ", ".join(str(p) for p in files.png))
    if videos:
        click.echo("videos: " + ", ".join(str(p) for p in videos))


def _demo_zoo(out: Path, entry, episodes: int, gif_seconds: float, progress: bool):
    """The body of ``demo``: evaluate ``entry`` and the follower in its env; report; a video per town."""
    import dataclasses

    from cli import environment, protocol, zoo
    from cli.drive import record_episodes
    from cli.evaluation import EpisodeSpec
    from cli.report import build_report

    rd = zoo.workspace(zoo.PREFIX + entry.name, out)
    meta = rd.read_eval_meta(missing_ok=True) or {}
    if meta.get("episodes_per_town") != episodes or meta.get("deterministic"):
        run_eval(rd.root, [], episodes, "auto", progress)
    fol = RunDir(out / registry.FOLLOWER / "seed_0")
    env = dict(rd.read_config()["env"])  # the follower drives the agent's towns (its map) and start noise
    if not fol.config.is_file() or fol.read_config().get("env") != env:
        cfg = dataclasses.replace(protocol.follower_config(0), env=env)
        protocol.prepare_run_dir(fol.root, cfg, overwrite=fol.config.is_file())
        fol.set_status("trained", steps=0)
    fol_meta = fol.read_eval_meta(missing_ok=True) if fol.reached("evaluated") else None
    if (fol_meta or {}).get("episodes_per_town") != episodes:
        run_eval(fol.root, [], episodes, "cpu", progress)
    # this demo's two runs only: an earlier demo into the same folder may have shown another agent
    files = build_report(out, out / "report", (), only=(rd.root, fol.root))
    videos = []
    episodes_run = rd.read_episodes()
    for town in environment.held_out_towns():  # its first successful evaluation episode (else the first)
        rows = [r for r in episodes_run if r["town"] == town]
        row = next((r for r in rows if r["success"] == "1"), rows[0])
        spec = EpisodeSpec(town, row["route"], int(row["env_seed"]))
        videos += record_episodes(rd, [spec], out / "videos", gif_seconds=gif_seconds)
    return files, videos


def _demo_runs(out: Path, algo: str, budget: str, seeds: list[int], episodes: int, progress: bool):
    """Train and evaluate the demo's runs and the follower; build the report (the body of ``demo``)."""
    from cli.report import build_report

    for s in seeds:
        rd = RunDir(out / algo / f"seed_{s}")
        if not rd.reached("trained"):
            run_train(algo, s, budget=budget, out=rd.root, resume=rd.config.is_file(), progress=progress)
        if not rd.reached("evaluated"):
            run_eval(rd.root, [], episodes, "auto", progress)
    fol = RunDir(out / registry.FOLLOWER / "seed_0")
    if not fol.reached("trained"):
        run_train(
            registry.FOLLOWER, 0, budget="none", out=fol.root, device="cpu", progress=False, overwrite=True
        )
    if not fol.reached("evaluated"):
        run_eval(fol.root, [], episodes, "cpu", progress)
    return build_report(out, out / "report", ())


if __name__ == "__main__":
    cli()
