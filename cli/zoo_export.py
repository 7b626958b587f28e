"""``town-gym zoo export``: a trained, evaluated run directory becomes a zoo agent with its card.

One command adds an agent (a camera agent of a finished run, say)::

    town-gym eval runs/cam_std_s2                      # the held-out table the card shows
    town-gym zoo export runs/cam_std_s2 --name dreamer_std_camera_carla --commit 8b7431f \\
        --command "town-gym train --algo dreamer_std --budget cpu_camera --seed 2 --set env.map=carla"

It loads the run's selected checkpoint, writes only its network weights as safetensors (no
optimiser, replay or counters), reads them back to check every tensor, and writes the card
files beside them (``cli/zoo/__init__.py`` lists them) into ``cli/zoo/agents/NAME/``, all at once
(a temporary folder, then a rename). Commit the folder to ship the agent.
"""

from __future__ import annotations

import os
import re
import shutil
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from cli import registry, zoo
from cli.rundir import RunDir, atomic_write_json, atomic_write_text

NAME_RE = re.compile(r"^[a-z0-9][a-z0-9_.-]{0,63}$")


def _weights_and_agent(model: Any, cfg: Mapping[str, Any], path: Path, facts: Mapping[str, Any]) -> None:
    """Write ``model``'s weights file (Dreamer: :func:`dreamer_plugin.save_weights`; SB3: its policy)."""
    from dreamer_plugin.weights import (
        FORMAT,
        is_dreamer_agent,
        save_weights,
        space_to_dict,
        write_tensors,
    )

    if is_dreamer_agent({"class": type(model).__name__}):
        save_weights(model, path, facts)
        return
    if type(model).__name__ not in zoo.sb3_classes():
        raise zoo.ZooError(
            f"cannot export a {type(model).__name__}: the zoo takes dreamer_plugin agents and SB3 builtins"
        )
    agent = {
        "class": type(model).__name__,
        "algo": cfg["algo"],
        "policy": cfg["policy"],
        "algo_kwargs": dict(cfg.get("algo_kwargs") or {}),
        "observation_space": space_to_dict(model.observation_space),
        "action_space": space_to_dict(model.action_space),
    }
    write_tensors(path, model.policy.state_dict(), {"format": FORMAT, "agent": agent, "facts": dict(facts)})


def _check_round_trip(model: Any, path: Path) -> None:
    """Read the written file back as the zoo will, and compare every tensor with the model's."""
    import torch

    back = zoo.load_weights(path, device="cpu")
    mine = {k: v.detach().cpu() for k, v in model.policy.state_dict().items()}
    theirs = {k: v.detach().cpu() for k, v in back.policy.state_dict().items()}
    if mine.keys() != theirs.keys() or not all(torch.equal(mine[k], theirs[k]) for k in mine):
        raise zoo.ZooError(f"{path}: the weights read back differ from the checkpoint's; nothing exported")


def env_labels(env: Mapping[str, Any]) -> tuple[str, str]:
    """The observation and map a run's environment uses (its settings, else the env's defaults)."""
    from town_gym.config import make_config

    cfg = make_config(**{k: v for k, v in env.items() if k not in ("towns", "route")})
    return str(cfg.observation), str(cfg.map)


def plot_curve(rd: RunDir, selected_step: int, out: Path, title: str) -> None:
    """The card's curve: source validation success (and, when logged, training return) against steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = rd.read_selection_rows()
    steps = [int(r["step"]) for r in rows]
    succ = [float(r["success_pct"]) for r in rows]
    ret_steps, rets = [], []
    logs = rd.progress_logs()
    if logs:
        from dreamer_plugin.auxiliary.diagnostics import STEP_KEY, read_progress

        col = "rollout/ep_rew_mean"
        prog = read_progress(logs, (STEP_KEY, col))
        keep = [
            i for i, (s, v) in enumerate(zip(prog[STEP_KEY], prog[col], strict=True)) if s == s and v == v
        ]
        ret_steps, rets = [prog[STEP_KEY][i] for i in keep], [prog[col][i] for i in keep]
    n = 2 if rets else 1
    fig, axes = plt.subplots(n, 1, figsize=(6.4, 2.6 * n), sharex=True, squeeze=False)
    ax = axes[0][0]
    ax.plot(steps, succ, "o-", color="tab:blue", label="source validation success")
    if selected_step in steps:
        ax.plot(
            [selected_step], [succ[steps.index(selected_step)]], "*", ms=14, color="tab:red", label="selected"
        )
    ax.set_ylabel("success [%]")
    ax.set_ylim(-3, 103)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title, fontsize=9)
    if rets:
        ax2 = axes[1][0]
        ax2.plot(ret_steps, rets, color="tab:green")
        # SB3 keeps its 100-episode window in memory only: a resumed process starts it afresh
        for i, (step, _) in enumerate(rd.resumed_progress_logs()):
            label = "resumed (the window restarts)" if i == 0 else None
            ax2.axvline(step, color="0.5", ls=":", lw=1, label=label)
        if ax2.get_legend_handles_labels()[0]:
            ax2.legend(loc="lower right", fontsize=8)
        ax2.set_ylabel("training return\n(last 100 episodes)")
        ax2.grid(alpha=0.3)
    axes[-1][0].set_xlabel("environment steps")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)


def heldout_table(aggregates: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """The card's held-out table (Markdown lines), one row per town."""
    from cli.report import markdown_table

    rows = [
        [
            town,
            f"{a['success_pct']:.1f} ({a['successes']}/{a['episodes']})",
            f"{a['distance_km']:.2f}",
            f"{a['collisions_per_km']:.2f}",
            f"{a['lane_invasions_per_100m']:.2f}",
            f"{a['off_center_m']:.2f}",
            f"{a['mean_speed_kmh']:.1f}",
        ]
        for town, a in sorted(aggregates.items())
    ]
    headers = [
        "town",
        "success [%]",
        "distance [km]",
        "collisions/km",
        "lane inv./100 m",
        "off-center [m]",
        "speed [km/h]",
    ]
    return markdown_table(headers, rows)


def card_markdown(card: Mapping[str, Any], config_text: str, aggregates: Mapping[str, Any]) -> str:
    """The card for people (``card.md``); ``config_text`` is the run's ``config.yaml`` as written."""
    held = ", ".join(f"{t} {v:.1f} %" for t, v in sorted(card["heldout_success_pct"].items()))
    run = card["run"]
    stopped = (
        ""
        if run["selection_final"]
        else f" The run was exported at {run['trained_steps']:,} of its {run['budget_steps']:,} steps "
        "(still training); the card is that snapshot's best checkpoint."
    )
    lines = [
        f"# zoo:{card['name']}",
        "",
        f"{card['display']} (`{card['algo']}`) on the `{card['observation']}` observation"
        + (f" ({card['observation_note']})" if card.get("observation_note") else "")
        + ", map "
        f"`{card['map']}`, budget `{card['preset']}`, seed {card['seed']}. Trained on the source towns "
        f"(Town05, Town06); the checkpoint selected by source-town validation is at step "
        f"{card['steps']:,} ({card['source_success_pct']:.1f} % validation success).{stopped} "
        f"Held-out success: {held}.",
        "",
        "## Held-out evaluation",
        "",
        *heldout_table(aggregates),
        "",
        f"Setting: {card['eval']['setting']}; evaluation seed {card['eval']['eval_seed']}. Reproduce it:",
        "",
        "```bash",
        f"town-gym eval zoo:{card['name']} --episodes {card['eval']['episodes_per_town']}"
        + (" --deterministic" if card["eval"]["deterministic"] else ""),
        "```",
        "",
        "## Training",
        "",
        f"Commit `{card['commit']}`. Command:",
        "",
        "```bash",
        card["command"],
        "```",
        "",
        f"![curve]({zoo.CURVE_PNG})",
        "",
        "Resolved configuration (`config.yaml`):",
        "",
        "```yaml",
        config_text.rstrip(),
        "```",
        "",
        "## File",
        "",
        f"`{card['file']}`: {card['size_bytes']:,} bytes, sha256 `{card['sha256']}`, checked on every "
        f"load. Network weights only (safetensors; no optimiser state, no pickle): "
        f'`{card["format"]}`. Load it with `cli.zoo.load("zoo:{card["name"]}")`'
        + (" or `dreamer_plugin.load(path)`." if card["format"] == "dreamer_plugin" else "."),
        "",
    ]
    return "\n".join(lines)


def _zoo_size(dest: Path, skip: str) -> int:
    return sum(p.stat().st_size for p in dest.glob("*/*") if p.is_file() and p.parent.name != skip)


def export_run(
    run_dir: Path,
    name: str,
    commit: str,
    command: str,
    dest: Path | None = None,
    overwrite: bool = False,
    echo: Callable[[str], None] = print,
) -> zoo.ZooEntry:
    """Export an evaluated run's selected checkpoint into the zoo as agent ``name``.

    Args:
        run_dir: a run directory with ``selection.json`` and a clean held-out evaluation (``eval/``).
        name: the agent's name (lower case letters, digits, ``_.-``).
        commit: the code commit the run was trained from.
        command: the exact ``town-gym train`` command that trained it.
        dest: the zoo folder (default: the package's, :data:`cli.zoo.ZOO_DIR`).
        overwrite: replace an agent of that name.
        echo: progress lines.

    Raises:
        ZooError: a bad name, a run that is not selected or evaluated, or files over the size limits.
    """
    from cli.evaluation import load_selected_actor

    rd = RunDir(Path(run_dir))
    if not NAME_RE.match(name):
        raise zoo.ZooError(
            f"zoo name {name!r}: use 1-64 lower-case letters, digits and _.- (first a letter or digit)"
        )
    if not commit.strip() or not command.strip():
        raise zoo.ZooError("--commit and --command must name the commit and the training command of the run")
    dest = Path(zoo.ZOO_DIR if dest is None else dest)
    target = dest / name
    if target.exists() and not overwrite:
        raise zoo.ZooError(f"{target} exists; pass --overwrite to replace zoo agent {name}")
    cfg = rd.read_config()
    sel = rd.read_selection()
    if not rd.aggregates_json.is_file():
        raise zoo.ZooError(
            f"{rd.root} has no held-out evaluation (eval/aggregates.json); run `town-gym eval {rd.root}`"
        )
    aggregates = rd.read_aggregates()
    rd.read_episodes()  # complete and readable
    meta = rd.read_eval_meta()
    if int(meta.get("checkpoint_step", -1)) != int(sel["selected_step"]):
        raise zoo.ZooError(
            f"{rd.root}: eval/ scored step {meta.get('checkpoint_step')}, the selection is step "
            f"{sel['selected_step']}; rerun `town-gym eval {rd.root}`"
        )
    status = rd.status() if rd.status_file.is_file() else None
    observation, map_name = env_labels(cfg["env"])
    observation, observation_note = registry.acting_observation(observation, cfg.get("algo_kwargs") or {})
    echo(f"loading {rd.root / sel['checkpoint']}")
    actor, step = load_selected_actor(rd, cfg, device="cpu")
    model = actor.model
    dest.mkdir(parents=True, exist_ok=True)
    tmp = dest / f".{name}.export.tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    try:
        weights = tmp / zoo.WEIGHTS
        facts = {"zoo_name": name, "commit": commit, "algo": str(cfg["algo"]), "selected_step": int(step)}
        _weights_and_agent(model, cfg, weights, facts)
        _check_round_trip(model, weights)
        from dreamer_plugin.weights import is_dreamer_agent, sha256_of

        size = weights.stat().st_size
        if size > zoo.MAX_FILE_BYTES:
            raise zoo.ZooError(f"{name}: weights are {size / 2**20:.1f} MB, over the zoo's 25 MB per file")
        sel_rows = rd.read_selection_rows()
        card = {
            "name": name,
            "display": str(cfg.get("display") or cfg["algo"]),
            "algo": str(cfg["algo"]),
            "observation": observation,
            **({"observation_note": observation_note} if observation_note else {}),
            "map": map_name,
            "preset": str(cfg.get("budget", cfg.get("preset"))),  # the run's budget (`preset` before)
            "seed": int(cfg["seed"]),
            "steps": int(step),
            "source_success_pct": float(sel["success_pct"]),
            "heldout_success_pct": {t: float(a["success_pct"]) for t, a in sorted(aggregates.items())},
            "commit": commit.strip(),
            "file": zoo.WEIGHTS,
            "sha256": sha256_of(weights),
            "size_bytes": size,
            "format": "dreamer_plugin" if is_dreamer_agent({"class": type(model).__name__}) else "sb3",
            "class": type(model).__name__,
            "policy": str(cfg["policy"]),
            "command": command.strip(),
            "eval": {
                "episodes_per_town": int(meta["episodes_per_town"]),
                "eval_seed": int(meta["eval_seed"]),
                "deterministic": bool(meta["deterministic"]),
                "setting": str(meta.get("setting", "")),
                "aggregates": aggregates,
            },
            "run": {
                "source": str(rd.root),
                "selected_checkpoint": str(sel["checkpoint"]),
                "selection_final": bool(sel.get("final", False)),
                "trained_steps": max(int(r["step"]) for r in sel_rows),
                "budget_steps": int(cfg["steps"]),
                "status": status,
                "validations": len(sel_rows),
            },
            "config": cfg,
            "exported": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        }
        agent = RunDir(tmp)  # the agent's folder is shaped like an evaluated run directory
        shutil.copyfile(rd.config, agent.config)  # as the run wrote it
        shutil.copyfile(rd.selection_csv, agent.selection_csv)
        atomic_write_json(
            agent.selection_json, {**sel, "checkpoint": zoo.WEIGHTS, "source_checkpoint": sel["checkpoint"]}
        )
        agent.eval_dir.mkdir()
        for src, dst in (
            (rd.episodes_csv, agent.episodes_csv),
            (rd.aggregates_json, agent.aggregates_json),
            (rd.eval_meta, agent.eval_meta),
        ):
            shutil.copyfile(src, dst)
        plot_curve(
            rd, step, tmp / zoo.CURVE_PNG, f"zoo:{name}: {card['display']}, {observation}, map {map_name}"
        )
        atomic_write_json(tmp / zoo.CARD_JSON, card)
        atomic_write_text(tmp / zoo.CARD_MD, card_markdown(card, rd.config.read_text(), aggregates))
        total = _zoo_size(dest, name) + sum(p.stat().st_size for p in tmp.rglob("*") if p.is_file())
        if total > zoo.MAX_TOTAL_BYTES:
            raise zoo.ZooError(f"{name}: the zoo would hold {total / 2**20:.1f} MB, over its 80 MB")
        if target.exists():
            shutil.rmtree(target)
        os.replace(tmp, target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return zoo.get(name, dest)


def describe(found: Sequence[zoo.ZooEntry]) -> list[str]:
    """The lines of ``town-gym zoo``'s table."""
    if not found:
        return [f"the zoo ({zoo.ZOO_DIR}) holds no agent"]
    towns = sorted({t for e in found for t in e.card["heldout_success_pct"]})
    head = [
        "name",
        "algo",
        "obs",
        "map",
        "budget",
        "seed",
        "steps",
        "source %",
        *(f"{t} %" for t in towns),
        "MB",
    ]
    rows = [
        [
            e.name,
            e.card["algo"],
            e.card["observation"],
            e.card["map"],
            e.card["preset"],
            str(e.card["seed"]),
            f"{e.card['steps']:,}",
            f"{e.card['source_success_pct']:.1f}",
            *(
                f"{e.card['heldout_success_pct'][t]:.1f}" if t in e.card["heldout_success_pct"] else "-"
                for t in towns
            ),
            f"{e.weights.stat().st_size / 2**20:.1f}" if e.weights.is_file() else "missing",
        ]
        for e in found
    ]
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    fmt = lambda r: "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip()  # noqa: E731
    n_eps = {e.card["eval"]["episodes_per_town"] for e in found}
    eps = "/".join(str(n) for n in sorted(n_eps))
    note = f"held-out: {eps} episodes per town; cards: {zoo.ZOO_DIR}/NAME/card.md"
    return [fmt(head), *(fmt(r) for r in rows), note]
