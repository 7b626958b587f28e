"""Curves of the Dreamer driving learning check (docs/dreamer.md, "Driving check").

Reads each run directory's ``selection.csv`` (the source-town validations that ``town-gym train``
writes) and ``config.yaml``, and draws validation success, mean return and mean speed against
training steps, one line per run; ``--summary-csv`` also writes one row per run (budget, seed,
steps reached, best validation success and its step, wall time to the last validation).

    .venv/bin/python examples/plot_driving_check.py runs/drive_std_s0 runs/drive_sem_s0 \
        --png docs/images/dreamer_driving_curve.png --summary-csv docs/dreamer_driving_summary.csv

``--diagnostics PNG`` also draws the auxiliaries' training diagnostics of the runs that log them
(``dreamer_plugin.auxiliary.diagnostics``), joining a resumed run's logs. ``--actor PNG`` draws
each run's actor entropy against environment steps and against gradient updates: where the
actor commits (docs/dreamer.md, "Camera driving check": it commits after about the same number
of updates whatever the train ratio, so on less data at a higher ratio), and, for runs that log
it, how much its choice depends on the state (``train/actor_state_info``, I(S; A) in nats).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np
import yaml


def read_run(run: Path) -> tuple[dict, list[dict]]:
    """The run's config and its validation rows (one per validation, in step order)."""
    from cli.rundir import RunDir

    rd = RunDir(run)
    table, cfg_file = rd.selection_csv, rd.config
    for f in (table, cfg_file):
        if not f.is_file():
            raise SystemExit(f"{f}: not found; give run directories that `town-gym train` wrote")
    cfg = yaml.safe_load(cfg_file.read_text()) or {}
    with table.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise SystemExit(f"{table}: no validation rows yet; wait for the first validation")
    return cfg, rows


def wall_s(rows: list[dict]) -> float:
    """Wall time to the last validation, summed over the processes of a resumed run.

    ``wall_s`` counts from the run's start across resumes; runs of town-gym before that restarted
    it at 0 in each resumed process, and each such restart adds its predecessor's last value.
    """
    total, last = 0.0, 0.0
    for r in rows:
        w = float(r["wall_s"])
        if w < last:
            total += last
        last = w
    return total + last


def label(run: Path, cfg: dict, names: dict[Path, str]) -> str:
    if run in names:
        return names[run]
    return f"{cfg.get('algo', '?')} seed {cfg.get('seed', '?')} ({run.name})"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", type=Path, help="run directories of `town-gym train`")
    p.add_argument("--labels", nargs="+", default=None, help="legend labels, one per run")
    p.add_argument("--png", type=Path, default=Path("driving_check.png"))
    p.add_argument("--summary-csv", type=Path, default=None)
    p.add_argument("--diagnostics", type=Path, default=None,
                   help="also draw the paper's auxiliary diagnostics (semantic loss, town predictability) "
                        "of the runs that log them, from their logs/**/progress.csv, into this PNG")
    p.add_argument("--actor", type=Path, default=None,
                   help="also draw each run's actor entropy against env steps and gradient updates "
                        "(from its logs/**/progress.csv) into this PNG")
    p.add_argument("--title", default="Dreamer driving check: source-town validation (Town05, Town06)")
    args = p.parse_args(argv)
    if args.labels is not None and len(args.labels) != len(args.runs):
        raise SystemExit(f"--labels: {len(args.labels)} labels for {len(args.runs)} runs; give one per run")
    names = dict(zip(args.runs, args.labels, strict=True)) if args.labels else {}
    data = [(run, *read_run(run)) for run in args.runs]

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = (("success_pct", "validation success [%]"), ("mean_return", "mean episode return"),
              ("mean_speed_kmh", "mean speed [km/h]"))
    fig, axes = plt.subplots(1, len(panels), figsize=(14, 4))
    for run, cfg, rows in data:
        steps = [int(r["step"]) for r in rows]
        for ax, (key, _) in zip(axes, panels, strict=True):
            ax.plot(steps, [float(r[key]) for r in rows], marker="o", ms=3, label=label(run, cfg, names))
    for ax, (_, ylabel) in zip(axes, panels, strict=True):
        ax.set_xlabel("environment steps")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].set_ylim(-2, 102)
    axes[0].legend(fontsize=7)
    fig.suptitle(args.title)
    fig.tight_layout()
    args.png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.png, dpi=110)
    print(f"wrote {args.png}")

    if args.summary_csv is not None:
        fields = ["run", "algo", "budget", "seed", "steps_reached", "best_success_pct", "best_step",
                  "last_success_pct", "wall_min", "success_by_step"]
        args.summary_csv.parent.mkdir(parents=True, exist_ok=True)
        with args.summary_csv.open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=fields)
            w.writeheader()
            for run, cfg, rows in data:
                # the selected checkpoint (its `best` flag: ties go to fewer collisions), else the first best
                marked = [r for r in rows if str(r.get("best", "0")) == "1"]
                if marked:
                    best = marked[-1]
                else:
                    best = max(rows, key=lambda r: (float(r["success_pct"]), -int(r["step"])))
                w.writerow({
                    "run": names.get(run, run.name),
                    "algo": cfg.get("algo"),
                    "budget": cfg.get("budget", cfg.get("preset")),  # "preset": a run made before the rename
                    "seed": cfg.get("seed"),
                    "steps_reached": rows[-1]["step"],
                    "best_success_pct": f"{float(best['success_pct']):.1f}",
                    "best_step": best["step"],
                    "last_success_pct": f"{float(rows[-1]['success_pct']):.1f}",
                    "wall_min": f"{wall_s(rows) / 60:.1f}",
                    "success_by_step": " ".join(f"{r['step']}:{float(r['success_pct']):.0f}" for r in rows),
                })
        print(f"wrote {args.summary_csv}")

    if args.diagnostics is not None:
        from cli.rundir import RunDir
        from dreamer_plugin.auxiliary.diagnostics import plot_training_diagnostics

        logs = {label(run, cfg, names): RunDir(run).progress_logs() for run, cfg, _ in data}
        try:
            plot_training_diagnostics({k: v for k, v in logs.items() if v}, args.diagnostics)
        except ValueError as e:
            raise SystemExit(f"--diagnostics: {e}") from None
        print(f"wrote {args.diagnostics}")

    if args.actor is not None:
        plot_actor_entropy({label(run, cfg, names): run for run, cfg, _ in data}, args.actor, plt)
        print(f"wrote {args.actor}")
    return 0


def actor_entropy_series(run: Path) -> dict[str, np.ndarray] | None:
    """A run's env steps, gradient updates and actor entropy, its resumed logs joined; None if unlogged."""
    from cli.rundir import RunDir
    from dreamer_plugin.auxiliary.diagnostics import STEP_KEY, read_progress

    logs = RunDir(run).progress_logs()
    if not logs:
        return None
    cols = read_progress(logs, (STEP_KEY, "train/n_updates", "train/actor_entropy", "train/actor_state_info"))
    keep = np.isfinite(cols["train/actor_entropy"]) & np.isfinite(cols[STEP_KEY])
    if not keep.any():
        return None
    return {"steps": cols[STEP_KEY][keep], "updates": cols["train/n_updates"][keep],
            "entropy": cols["train/actor_entropy"][keep], "state_info": cols["train/actor_state_info"][keep]}


def plot_actor_entropy(runs: dict[str, Path], out: Path, plt) -> None:
    """Actor entropy against env steps and against updates, one line per run, into ``out``."""
    from town_gym.atomic_write import atomic_write

    series = {name: actor_entropy_series(run) for name, run in runs.items()}
    series = {name: s for name, s in series.items() if s is not None}
    if not series:
        raise SystemExit("--actor: none of the runs logged train/actor_entropy in logs/**/progress.csv")
    # runs that log I(S; A) (train/actor_state_info, since 2026-12-25) get a third panel
    info = any(np.isfinite(s["state_info"]).any() for s in series.values())
    fig, axes = plt.subplots(1, 3 if info else 2, figsize=(16 if info else 11, 3.8))
    for name, s in series.items():
        axes[0].plot(s["steps"], s["entropy"], label=name)
        ok = np.isfinite(s["updates"])
        axes[1].plot(s["updates"][ok], s["entropy"][ok], label=name)
        if info:
            ok = np.isfinite(s["state_info"])
            axes[2].plot(s["steps"][ok], s["state_info"][ok], label=name)
    uniform = float(np.log(147))  # the paper's 147 discrete actions
    for ax, xlabel in zip(axes[:2], ("environment steps", "gradient updates"), strict=True):
        ax.axhline(uniform, color="grey", lw=0.8, ls="--", label="uniform over the 147 actions")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("actor entropy [nats]")
        ax.grid(alpha=0.3)
    if info:
        axes[2].set_xlabel("environment steps")
        axes[2].set_ylabel("I(S; A) over replayed states [nats]")
        axes[2].set_title("0: the same action from every state", fontsize=8)
        axes[2].grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        atomic_write(out, lambda f: fig.savefig(f, format="png", dpi=110))
    finally:
        plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
