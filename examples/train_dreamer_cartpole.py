"""Train DreamerV3 (debug size, CPU) on CartPole-v1, evaluate it, and plot the learning curve.

    .venv/bin/python examples/train_dreamer_cartpole.py --steps 20000 --stop-at 450 --stop-evals 2 \
        --seed 0 --out runs/cartpole_s0
    .venv/bin/python examples/train_dreamer_cartpole.py --plot-only --out runs/cartpole_s0 \
        --extra-runs runs/cartpole_s1 runs/cartpole_s2 --png docs/images/dreamer_cartpole_curve.png \
        --summary-csv docs/dreamer_cartpole_summary.csv

Writes to --out: SB3 logs (stdout + csv), every training episode (train.monitor.csv),
EvalCallback's evaluations.npz, the final checkpoint
(+ its config JSON), summary.json and curve.png (copied to --png when given). With --plot-only,
--summary-csv writes one row per run (the --out run and every --extra-runs one).
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from collections import Counter
from pathlib import Path

import gymnasium as gym
import matplotlib
import numpy as np
import torch
from stable_baselines3.common.callbacks import EvalCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.logger import configure
from stable_baselines3.common.monitor import Monitor

from dreamer_plugin import DreamerV3
from dreamer_plugin.stop_rule import StopOnConsecutiveEvals

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=30_000, help="env step budget")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    p.add_argument(
        "--train-ratio", type=float, default=None, help="replayed steps per env step (default: the size's)"
    )
    p.add_argument("--eval-freq", type=int, default=2000, help="env steps between evaluations")
    p.add_argument(
        "--eval-episodes",
        type=int,
        default=10,
        help="episodes per evaluation (as many as the final one: --stop-at decides on the same evidence)",
    )
    p.add_argument(
        "--stop-at", type=float, default=None, help="stop once --stop-evals evaluations in a row reach this"
    )
    p.add_argument(
        "--stop-evals",
        type=int,
        default=2,
        help="with --stop-at: evaluations in a row that must reach it (1: SB3's threshold stop)",
    )
    p.add_argument("--out", type=Path, default=Path("runs/dreamer_cartpole"))
    p.add_argument("--png", type=Path, default=None, help="also save the curve here")
    p.add_argument(
        "--override", type=json.loads, default={}, help="extra config as JSON, e.g. '{\"actor_lr\": 1e-4}'"
    )
    p.add_argument(
        "--plot-only", action="store_true", help="only redraw the curve of an existing --out folder"
    )
    p.add_argument(
        "--extra-runs", type=Path, nargs="*", default=[], help="with --plot-only: overlay these runs"
    )
    p.add_argument(
        "--summary-csv", type=Path, default=None, help="with --plot-only: write one CSV row per run here"
    )
    args = p.parse_args()
    if args.plot_only and args.summary_csv:
        write_summary_csv([args.out, *args.extra_runs], args.summary_csv)
    if args.plot_only:
        summary_path = args.out / "summary.json"
        note = "partial run"
        if summary_path.exists():
            sm = json.loads(summary_path.read_text())
            note = f"{sm['threads']} thread(s), {sm['wall_s'] / 60:.0f} min"
            note += "".join(f", {k} {v:g}" for k, v in sm.get("override", {}).items())
        plot(args.out, args.png, note, args.extra_runs)
        return

    args.out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(args.threads)
    env = Monitor(gym.make("CartPole-v1"), filename=str(args.out / "train"))  # train.monitor.csv
    extra = {} if args.train_ratio is None else {"train_ratio": args.train_ratio}
    model = DreamerV3("MlpPolicy", env, seed=args.seed, size="debug", **extra, **args.override)
    model.set_logger(configure(str(args.out), ["stdout", "csv"]))
    ends = EpisodeEnds(gym.make("CartPole-v1"))
    eval_env = Monitor(ends)
    stop = StopOnConsecutiveEvals(args.stop_at, args.stop_evals, verbose=1) if args.stop_at else None
    eval_cb = EvalCallback(
        eval_env,
        n_eval_episodes=args.eval_episodes,
        eval_freq=args.eval_freq,
        log_path=str(args.out),
        best_model_save_path=None,
        deterministic=True,
        callback_after_eval=stop,
        verbose=1,
    )
    t0 = time.time()
    model.learn(args.steps, callback=eval_cb, log_interval=10)
    wall = time.time() - t0
    model.save(args.out / "final")
    during = len(ends.ends)
    mean, std = evaluate_policy(model, eval_env, n_eval_episodes=10, deterministic=True)
    summary = {
        "seed": args.seed,
        "env_steps": model.num_timesteps,
        "updates": model._n_updates,
        "wall_s": round(wall, 1),
        "final_eval_mean": float(mean),
        "final_eval_std": float(std),
        "threads": args.threads,
        "train_ratio": model.cfg.train_ratio,
        "override": args.override,
        "stop_at": args.stop_at,
        "stop_evals": args.stop_evals if args.stop_at else None,
        # why the episodes ended: one count per evaluation during training, and the final one
        "evaluation_episode_ends": ends_by_evaluation(ends.ends[:during], args.eval_episodes),
        "final_episode_ends": ends_by_evaluation(ends.ends[during:], 10)[0],
    }
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary))

    note = f"{args.threads} thread(s), {wall / 60:.0f} min" + "".join(
        f", {k} {v:g}" for k, v in args.override.items()
    )
    plot(args.out, args.png, note)


class EpisodeEnds(gym.Wrapper):
    """Record why each episode of the wrapped CartPole ends: cart position, pole angle or time limit.

    CartPole-v1 terminates when ``|x| > 2.4`` (cart position) or ``|theta| > 12 deg`` (pole angle)
    and truncates at its time limit (500 steps); ``ends`` gets one ``(length, cause)`` per finished episode.
    """

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.ends: list[tuple[int, str]] = []
        self._length = 0

    def reset(self, **kwargs):
        self._length = 0
        return self.env.reset(**kwargs)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._length += 1
        if terminated or truncated:
            base = self.env.unwrapped
            if truncated and not terminated:
                cause = "time limit"
            elif abs(obs[0]) > base.x_threshold:
                cause = "cart position"
            else:
                cause = "pole angle"
            self.ends.append((self._length, cause))
        return obs, reward, terminated, truncated, info


def ends_by_evaluation(ends: list[tuple[int, str]], episodes: int) -> list[dict[str, int]]:
    """Count the causes per block of ``episodes`` episodes (one block per evaluation, the final last)."""
    full = len(ends) - len(ends) % episodes
    return [dict(Counter(cause for _, cause in ends[i : i + episodes])) for i in range(0, full, episodes)]


def write_summary_csv(runs: list[Path], path: Path) -> None:
    """One row per run folder: seed, budget used, wall time, final evaluation, evaluation curve.

    A run stopped before it finished (no summary.json) gets a row with ``status`` "stopped" and
    its evaluations so far; its final-evaluation fields stay empty.

    Raises:
        SystemExit: If a run folder has no evaluations.npz (not a run of this script).
    """
    rows = []
    for run in runs:
        sp, ev = run / "summary.json", run / "evaluations.npz"
        if not ev.exists():
            raise SystemExit(f"{run}: no evaluations.npz; pass run folders written by this script")
        evals = np.load(ev)
        means = evals["results"].mean(1)
        curve = " ".join(f"{int(t)}:{m:.0f}" for t, m in zip(evals["timesteps"], means, strict=True))
        row = {"run": run.name, "status": "stopped", "seed": "", "env_steps": int(evals["timesteps"][-1])}
        row.update(updates="", wall_min="", final_eval_mean="", final_eval_std="", train_ratio="")
        row.update(threads="", override="", stop_rule="", evaluations_step_mean=curve)
        if sp.exists():
            sm = json.loads(sp.read_text())
            row.update(
                status="finished",
                seed=sm["seed"],
                env_steps=sm["env_steps"],
                updates=sm["updates"],
                wall_min=round(sm["wall_s"] / 60, 1),
                final_eval_mean=round(sm["final_eval_mean"], 1),
                final_eval_std=round(sm["final_eval_std"], 1),
                train_ratio=sm["train_ratio"],
                threads=sm["threads"],
                override=json.dumps(sm.get("override", {})),
                stop_rule=_stop_rule(sm),
            )
        rows.append(row)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def _stop_rule(summary: dict) -> str:
    """How a run was allowed to stop, in words (runs from before the field was recorded: empty)."""
    if "stop_at" not in summary:
        return ""
    if summary["stop_at"] is None:
        return "whole budget"
    return f"{summary['stop_evals']} evaluation(s) in a row >= {summary['stop_at']:g}"


def plot(out: Path, png: Path | None, note: str, extra: list[Path] = ()) -> None:
    """Plot training and evaluation returns of a run folder to out/curve.png (and ``png``).

    ``extra`` run folders add their evaluation curves (labelled from their summary.json).
    """
    ev = np.load(out / "evaluations.npz")
    fig, ax = plt.subplots(figsize=(6.5, 4.4), dpi=120)
    monitor = out / "train.monitor.csv"
    if monitor.exists():
        # every training episode (sampled actions): SB3's rollout/ep_rew_mean averages the last 100,
        # which after the policy is solved spans most of the run (the 100 episodes before 500-step
        # ones are short) and lags it by thousands of steps
        eps = np.atleast_1d(np.genfromtxt(monitor, delimiter=",", names=True, skip_header=1))
        ends = np.cumsum(eps["l"])
        ax.plot(ends, eps["r"], ".", color="0.6", ms=3, label="training episodes (sampled actions)")
    else:
        prog = np.genfromtxt(out / "progress.csv", delimiter=",", names=True, invalid_raise=False)
        if prog.size and "rolloutep_rew_mean" in prog.dtype.names:
            ok = ~np.isnan(prog["rolloutep_rew_mean"])
            ax.plot(
                prog["timetotal_timesteps"][ok],
                prog["rolloutep_rew_mean"][ok],
                color="0.6",
                lw=1,
                label="training episodes (sampled actions, mean of last 100: lags)",
            )
    res = ev["results"]
    main_label = ""
    if (out / "summary.json").exists():
        sm = json.loads((out / "summary.json").read_text())
        main_label = f", seed {sm.get('seed', '?')}, train ratio {sm.get('train_ratio', 0):g}"
    ax.errorbar(
        ev["timesteps"],
        res.mean(1),
        yerr=res.std(1),
        fmt="o-",
        ms=3,
        lw=1.5,
        capsize=2,
        label=f"evaluation{main_label} ({res.shape[1]} episodes, deterministic)",
    )
    for run in extra:
        ev2 = np.load(run / "evaluations.npz")
        sp = run / "summary.json"
        label = run.name
        if sp.exists():
            sm = json.loads(sp.read_text())
            label = f"seed {sm.get('seed', '?')}, train ratio {sm.get('train_ratio', 0):g}" + "".join(
                f", {k} {v:g}" for k, v in sm.get("override", {}).items()
            )
        else:
            label += " (partial run)"
        r2 = ev2["results"]
        ax.errorbar(
            ev2["timesteps"],
            r2.mean(1),
            yerr=r2.std(1),
            fmt="s--",
            ms=3,
            lw=1,
            capsize=2,
            label=f"evaluation, {label}",
        )
    ax.axhline(450, color="tab:red", ls="--", lw=1, label="450 (the check)")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode return")
    ax.set_ylim(0, 520)
    ax.set_title(f"DreamerV3 debug size on CartPole-v1 (CPU, {note})", fontsize=9)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "curve.png")
    if png:
        png.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(png)


if __name__ == "__main__":
    main()
