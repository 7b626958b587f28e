"""The paper's source-training diagnostic figure from SB3 ``progress.csv`` logs.

Two panels over environment steps: the semantic rollout loss ``train/aux/sem`` of the
rollout-enabled runs, and the predictability gain ``train/aux/probe_gain`` of the feature each
run's domain head sees (values near 0: the two source towns are no more predictable than their
label frequencies). A source-only sanity check, not evidence of held-out-town invariance::

    from dreamer_plugin.auxiliary.diagnostics import plot_training_diagnostics
    plot_training_diagnostics({"Sem+Adv-Aux": "runs/ours/progress.csv",
                               "Dreamer-DANN": "runs/dann/progress.csv"}, "diagnostics.png")
"""

from __future__ import annotations

import csv
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from town_gym.atomic_write import atomic_write

__all__ = ["read_progress", "plot_training_diagnostics"]

STEP_KEY = "time/total_timesteps"
PANELS = (
    ("train/aux/sem", "semantic rollout loss (1 - cos)"),
    ("train/aux/probe_gain", "source-town predictability gain (nats)"),
)


def _read_one(path: str | os.PathLike, keys: tuple[str, ...]) -> dict[str, np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    out = {}
    for key in keys:
        out[key] = np.array([float(r[key]) if r.get(key) not in (None, "") else np.nan for r in rows])
    return out


def read_progress(
    path: str | os.PathLike | Sequence[str | os.PathLike], keys: tuple[str, ...]
) -> dict[str, np.ndarray]:
    """Columns of an SB3 ``progress.csv`` as float arrays (``nan`` where a row has no value).

    Args:
        path: one ``progress.csv``, or the logs of one run's processes in training order (a run
            that was resumed: ``cli.rundir.RunDir.progress_logs()``). A later log replaces the
            rows of the earlier ones from its first logged step on, since a resumed process
            repeats the steps after its checkpoint; the killed process's rows before that stay.
        keys: the columns to read (``time/total_timesteps`` must be one of them to join logs).

    Raises:
        FileNotFoundError: If a log does not exist.
        ValueError: If several logs are given without ``time/total_timesteps`` among ``keys``.
    """
    if isinstance(path, (str, os.PathLike)):
        return _read_one(path, keys)
    if not path:
        raise ValueError("no progress.csv given")
    if len(path) == 1:
        return _read_one(path[0], keys)
    if STEP_KEY not in keys:
        raise ValueError(f"joining {len(path)} logs needs {STEP_KEY!r} among the keys")
    parts = [_read_one(p, keys) for p in path]
    firsts = [float(np.nanmin(q[STEP_KEY])) if np.isfinite(q[STEP_KEY]).any() else np.inf for q in parts]
    kept = []
    for i, part in enumerate(parts):
        keep = ~(part[STEP_KEY] >= min(firsts[i + 1 :], default=np.inf))
        kept.append({k: v[keep] for k, v in part.items()})
    return {k: np.concatenate([part[k] for part in kept]) for k in keys}


def plot_training_diagnostics(
    runs: Mapping[str, str | os.PathLike | Sequence[str | os.PathLike]], out: str | os.PathLike
) -> Path:
    """Plot the semantic loss and the predictability gain of several runs side by side.

    Args:
        runs: Label -> ``progress.csv`` of a run logged with a ``csv`` SB3 logger, or the list of
            a resumed run's logs (see :func:`read_progress`).
        out: PNG to write (written to a temporary file, then renamed).

    Returns:
        The PNG path.

    Raises:
        ValueError: If no run logged either quantity.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    drawn = 0
    for label, path in runs.items():
        cols = read_progress(path, (STEP_KEY, *(k for k, _ in PANELS)))
        for ax, (key, _) in zip(axes, PANELS, strict=True):
            keep = np.isfinite(cols[key]) & np.isfinite(cols[STEP_KEY])
            if keep.any():
                ax.plot(cols[STEP_KEY][keep], cols[key][keep], label=label)
                drawn += 1
    if drawn == 0:
        plt.close(fig)
        raise ValueError(
            f"none of the runs logged {[k for k, _ in PANELS]}; log with SB3's csv format "
            "(model.set_logger(configure(folder, ['csv'])))"
        )
    for ax, (_, title) in zip(axes, PANELS, strict=True):
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("environment steps")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    axes[1].axhline(0.0, color="grey", lw=0.8)
    fig.tight_layout()
    try:
        return atomic_write(out, lambda f: fig.savefig(f, format="png", dpi=120))
    finally:
        plt.close(fig)
