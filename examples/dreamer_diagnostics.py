"""Look at what a Dreamer run's world model sees and predicts (docs/dreamer.md, "Camera driving check").

For one checkpoint of a run directory that ``town-gym train`` wrote (default: the latest), with
the replay saved beside it, this writes into ``--out``:

- ``recon.png``: replayed camera frames (odd rows) above the decoder's reconstructions (even rows);
- ``openloop.png``: real frames above open-loop imagination: the posterior filters the first
  ``--context`` frames, then the prior rolls forward under the logged actions, decoded;
- ``reward.png``: predicted against real rewards (posterior, and open-loop);
- ``curves.png``: the training log's actor entropy, value and return scale, and the model losses,
  against gradient updates;
- ``summary.json``: reconstruction error against the mean-frame baseline, reward fit, the
  checkpoint's step, and (on the paper's 147 actions) the action probe: the imagined reward sum
  over ``--probe-horizon`` steps and the critic's value at their end under each of a few held
  actions (full throttle, coasting, full brake, ...) from the same replayed start states, and
  with ``--env-probe N`` what the environment pays for the same held actions from N crawled
  starts;
- with ``--latent-probe N``, the latent probe (``diagnostics.latent_probe``): how well linear
  readouts recover the lateral offset, heading error and speed from the model state, from the
  frame's embedding alone, and open loop from the prior, over N driven episodes.

    .venv/bin/python examples/dreamer_diagnostics.py /work/runs/cam_std_s2 --out docs/images/cam_diag

A shipped Dreamer agent (``zoo:NAME``) has weights and no replay, so for it only the steering
and latent probes run (``--steer-probe N`` or ``--latent-probe N``): a control on an agent
that keeps its lane.

    .venv/bin/python examples/dreamer_diagnostics.py zoo:dreamer_std_state_carla --out /tmp/ctl \
        --steer-probe 16 --steer-horizon 32

It loads a copy of the checkpoint's state: nothing in the run directory is written.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch
import yaml

from cli import registry, zoo
from cli.resume import REPLAY_SUFFIX
from cli.rundir import RunDir
from dreamer_plugin import diagnostics
from dreamer_plugin.auxiliary.diagnostics import read_progress
from town_gym.vehicle.actions import N_ACTIONS, control_to_index

CURVE_KEYS = (
    "time/total_timesteps",
    "train/n_updates",
    "train/actor_entropy",
    "train/value",
    "train/imag_return",
    "train/retnorm_scale",
    "train/loss_dec",
    "train/loss_reward",
    "train/loss_dyn",
)


def load(run: Path, step: int | None):
    rd = RunDir(run)
    cfg = yaml.safe_load(rd.config.read_text()) or {}
    steps = rd.checkpoint_steps()
    if not steps:
        raise SystemExit(f"{rd.checkpoints}: no step_<N>.zip checkpoint yet; wait for the first validation")
    step = steps[-1] if step is None else step
    if step not in steps:
        raise SystemExit(f"{run}: no checkpoint of step {step}; saved steps: {steps}")
    cls = registry.get_algorithm(cfg["algo"]).load()
    model = cls.load(str(rd.checkpoint(step)), device="cpu")
    manifest = rd.side_file(step, REPLAY_SUFFIX)
    if not manifest.is_file():
        raise SystemExit(f"{manifest}: no replay saved with this checkpoint; diagnostics need one")
    model.load_replay(manifest)
    return model, step


def plot_rewards(png: Path, pred, ol_real, ol_pred, context: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(13, 3.8))
    r, rp = pred.reward.ravel(), pred.reward_pred.ravel()
    ax[0].scatter(r, rp, s=4, alpha=0.4)
    lim = [min(r.min(), rp.min()), max(r.max(), rp.max())]
    ax[0].plot(lim, lim, "k--", lw=0.8)
    ax[0].set(xlabel="real reward", ylabel="predicted (posterior)", title="reward head, every step")
    ax[1].scatter(ol_real[:, context:].ravel(), ol_pred[:, context:].ravel(), s=4, alpha=0.4, c="C1")
    ax[1].plot(lim, lim, "k--", lw=0.8)
    ax[1].set(xlabel="real reward", ylabel="predicted (open loop)", title="imagined steps")
    ax[2].plot(ol_real[0], label="real")
    ax[2].plot(ol_pred[0], label="predicted")
    ax[2].axvline(context - 0.5, color="k", lw=0.8, ls=":")
    ax[2].set(xlabel="step of sequence 0", ylabel="reward", title="open loop from the dotted line")
    ax[2].legend()
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def plot_curves(png: Path, rd: RunDir) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    logs = rd.progress_logs()
    if not logs:
        return
    cols = read_progress(logs, CURVE_KEYS)
    # SB3's logger writes the training metrics in rows of their own, without the env step count
    keep = np.isfinite(cols["train/n_updates"]) & np.isfinite(cols["train/actor_entropy"])
    cols = {k: v[keep] for k, v in cols.items()}
    x = cols["train/n_updates"]
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
    ax[0].plot(x, cols["train/actor_entropy"])
    ax[0].axhline(np.log(147), color="k", lw=0.8, ls=":", label="uniform over 147")
    ax[0].set(title="actor entropy (nats)", xlabel="gradient updates")
    ax[0].legend()
    for k in ("train/value", "train/imag_return", "train/retnorm_scale"):
        ax[1].plot(x, cols[k], label=k.split("/")[1])
    ax[1].set(title="value scale", xlabel="gradient updates")
    ax[1].legend()
    for k in ("train/loss_dec", "train/loss_reward", "train/loss_dyn"):
        ax[2].plot(x, cols[k], label=k.split("/")[1])
    ax[2].set(title="world model losses", xlabel="gradient updates", yscale="log")
    ax[2].legend()
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def _one_hot(steer: float, throttle: float, brake: float) -> np.ndarray:
    v = np.zeros(N_ACTIONS, np.float32)
    v[control_to_index(steer, throttle, brake)] = 1.0
    return v


#: The held actions of the probe: straight on at full throttle, coasting, full brake, and steering.
PROBE_ACTIONS = {
    "full_throttle": _one_hot(0.0, 1.0, 0.0),
    "half_throttle": _one_hot(0.0, 0.5, 0.0),
    "coast": _one_hot(0.0, 0.0, 0.0),
    "full_brake": _one_hot(0.0, 0.0, 1.0),
    "half_throttle_left": _one_hot(0.5, 0.5, 0.0),
    "half_throttle_right": _one_hot(-0.5, 0.5, 0.0),
}


def env_probe(cfg: dict, episodes: int, horizon: int, crawl: int = 60) -> dict[str, dict[str, float]]:
    """The environment's answer to the action probe, on the run's map and source towns.

    Each of ``episodes`` starts crawls ``crawl`` steps under uniformly random actions (what a
    near-uniform policy does, so the states are like the replay's), then holds each probe action
    for ``horizon`` steps from that same state (the same seeds for every action). The reward does
    not depend on the observation, so the env runs with the cheap state vector.
    """
    import gymnasium as gym

    env_kwargs = {**(cfg.get("env") or {}), "observation": "state"}
    env_kwargs.pop("camera", None)
    sums: dict[str, list[float]] = {name: [] for name in PROBE_ACTIONS}
    for ep in range(episodes):
        for name, vec in PROBE_ACTIONS.items():
            env = gym.make(cfg.get("env_id", "TownGym/SourceTowns-v0"), **env_kwargs)
            env.reset(seed=1000 + ep)
            rng = np.random.default_rng(ep)
            for _ in range(crawl):
                env.step(int(rng.integers(N_ACTIONS)))
            total = 0.0
            for _ in range(horizon):
                _, r, terminated, truncated, _ = env.step(int(vec.argmax()))
                total += float(r)
                if terminated or truncated:
                    break
            sums[name].append(total)
            env.close()
    return {k: {"reward_sum": float(np.mean(v)), "reward_sum_std": float(np.std(v))} for k, v in sums.items()}


#: The probes' starts: the largest start noise the env allows, so the car begins off the path
#: by different amounts to either side (steering, latent and ``feature_probe.py``'s probes).
PROBE_START_NOISE = {"start_lateral_noise": 0.7, "start_heading_noise": 0.3}


#: The steering probe's actions (env indices): half throttle, steering from 0.25 left to 0.25 right.
STEER_ACTIONS = {
    "left_0.25": control_to_index(0.25, 0.5, 0.0),
    "left_0.1": control_to_index(0.1, 0.5, 0.0),
    "straight": control_to_index(0.0, 0.5, 0.0),
    "right_0.1": control_to_index(-0.1, 0.5, 0.0),
    "right_0.25": control_to_index(-0.25, 0.5, 0.0),
}


def steer_summary(model, cfg: dict, starts: int, horizon: int) -> dict:
    """The steering probe (``diagnostics.steer_probe``) from ``starts`` perturbed source-town starts.

    The starts use the largest start noise the env allows (0.7 m lateral, 0.3 rad heading) and
    6 warm-up steps of half throttle, straight, so the car is off the path by different amounts
    to either side. Reports, over the starts, how often the model's best steering action is the
    env's, the mean rank correlation of the two over the five actions, and both sets of sums.
    """
    from scipy.stats import spearmanr

    from cli import environment

    env_kwargs = {**(cfg.get("env") or {}), **PROBE_START_NOISE}
    # the real sums need no frames: the same env on the state vector (as env_probe)
    reward_kwargs = {k: v for k, v in env_kwargs.items() if k != "camera"} | {"observation": "state"}
    rows = diagnostics.steer_probe(
        model,
        lambda: environment.make_env(environment.SOURCE_ENV_ID, env_kwargs),
        list(range(starts)),
        STEER_ACTIONS["straight"],
        STEER_ACTIONS,
        horizon=horizon,
        make_reward_env=lambda: environment.make_env(environment.SOURCE_ENV_ID, reward_kwargs),
    )
    names = list(STEER_ACTIONS)
    agree, rhos = 0, []
    for r in rows:
        m = [r[f"model/{n}"] for n in names]
        e = [r[f"env/{n}"] for n in names]
        agree += int(np.argmax(m) == np.argmax(e))
        rho = spearmanr(m, e).statistic
        if np.isfinite(rho):
            rhos.append(float(rho))
    return {
        "starts": len(rows),
        "horizon": horizon,
        "best_action_agrees": agree,
        "mean_rank_correlation": float(np.mean(rhos)) if rhos else float("nan"),
        "rows": rows,
    }


def latent_summary(model, cfg: dict, episodes: int, max_steps: int) -> dict:
    """The latent probe (``diagnostics.latent_probe``) on ``episodes`` perturbed source-town starts.

    The starts use the steering probe's start noise (0.7 m, 0.3 rad), so the car begins off the
    path by different amounts to either side, and the actor drives with held random actions
    mixed in: the readouts see offsets, headings and speeds the committed policy alone would not.
    """
    from cli import environment

    env_kwargs = {**(cfg.get("env") or {}), **PROBE_START_NOISE}
    try:
        return diagnostics.latent_probe(
            model,
            lambda: environment.make_env(environment.SOURCE_ENV_ID, env_kwargs),
            list(range(episodes)),
            max_steps=max_steps,
        )
    except ValueError as e:  # too few frames on the road to fit and score the readouts
        raise SystemExit(f"--latent-probe {episodes}: {e}") from None


def zoo_probe(a: argparse.Namespace) -> None:
    """The steering and latent probes of a shipped Dreamer agent (weights only: nothing replay-based)."""
    if not (a.steer_probe or a.latent_probe):
        raise SystemExit(
            f"{a.run}: a zoo agent has no replay; give --steer-probe N or --latent-probe N"
            " (the probes it supports)"
        )
    try:
        entry = zoo.get(a.run)
        model = zoo.load(a.run, device="cpu")
    except zoo.ZooError as e:
        raise SystemExit(str(e)) from None
    if not hasattr(getattr(model, "policy", None), "wm"):
        algo = entry.card["algo"]
        raise SystemExit(f"{a.run}: not a Dreamer agent ({algo}); the probe needs a world model")
    summ = {
        "run": a.run,
        "step": int(entry.card["steps"]),
    }
    cfg = {"env": entry.env_settings()}
    if a.steer_probe:
        summ["steer_probe"] = steer_summary(model, cfg, a.steer_probe, a.steer_horizon)
    if a.latent_probe:
        summ["latent_probe"] = latent_summary(model, cfg, a.latent_probe, a.latent_steps)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "summary.json").write_text(json.dumps(summ, indent=2) + "\n")
    json.dump(summ, sys.stdout, indent=2)
    print()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", help="a run directory, or zoo:NAME (then only the steering and latent probes)")
    p.add_argument("--step", type=int, default=None, help="checkpoint step (default: the latest)")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--batch", type=int, default=6, help="replayed sequences drawn")
    p.add_argument("--length", type=int, default=32, help="steps per sequence")
    p.add_argument("--context", type=int, default=8, help="open loop: filtered steps before imagining")
    p.add_argument("--every", type=int, default=2, help="draw every n-th frame of a sequence")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--probe-horizon", type=int, default=15, help="imagined steps per held action of the probe"
    )
    p.add_argument("--env-probe", type=int, default=0, metavar="N",
                   help="also hold the probe's actions in the real env from N crawled start states")
    p.add_argument("--steer-probe", type=int, default=0, metavar="N",
                   help="also probe steering from N perturbed starts: imagined against real rewards")
    p.add_argument("--steer-horizon", type=int, default=8, help="steps each steering action is held")
    p.add_argument("--latent-probe", type=int, default=0, metavar="N",
                   help="also read offset, heading and speed out of the latent over N driven episodes")
    p.add_argument("--latent-steps", type=int, default=60, help="steps per latent-probe episode, at most")
    a = p.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(a.seed)
    if zoo.is_zoo(a.run):
        zoo_probe(a)
        return
    a.run = Path(a.run)
    model, step = load(a.run, a.step)
    latent = None
    if a.latent_probe:  # first: it can fail on too few frames, before anything is written
        cfg = yaml.safe_load(RunDir(a.run).config.read_text()) or {}
        latent = latent_summary(model, cfg, a.latent_probe, a.latent_steps)
    model.replay_buffer.rng = np.random.default_rng(a.seed)
    batch = diagnostics.sample_batch(model, a.batch, a.length)
    pred = diagnostics.predict_batch(model, batch)
    real, imag, ol_real, ol_pred = diagnostics.open_loop(model, batch, a.context)
    a.out.mkdir(parents=True, exist_ok=True)
    from PIL import Image

    if pred.frames is not None:
        rows = [r for i in range(a.batch) for r in (pred.frames[i], pred.recon[i])]
        Image.fromarray(diagnostics.image_strip(rows, a.every)).save(a.out / "recon.png")
        rows = [r for i in range(a.batch) for r in (real[i], imag[i])]
        Image.fromarray(diagnostics.image_strip(rows, a.every)).save(a.out / "openloop.png")
    plot_rewards(a.out / "reward.png", pred, ol_real, ol_pred, a.context)
    plot_curves(a.out / "curves.png", RunDir(a.run))
    summ = {"run": str(a.run), "step": step, **diagnostics.summary(pred)}
    ol = ol_pred[:, a.context :] - ol_real[:, a.context :]
    summ["openloop_reward_mae"] = float(np.abs(ol).mean())
    if getattr(model.action_space, "n", None) is not None:  # how much the actor reads its state
        summ["actor_choice"] = diagnostics.actor_choice(model, batch)
    if getattr(model.action_space, "n", None) == N_ACTIONS:  # the paper's 147 discrete actions
        probe = diagnostics.action_probe(model, batch, PROBE_ACTIONS, a.context, a.probe_horizon)
        summ["action_probe"] = {"horizon": a.probe_horizon, **probe}
        if a.env_probe:
            cfg = yaml.safe_load(RunDir(a.run).config.read_text()) or {}
            summ["env_probe"] = {"horizon": a.probe_horizon, "episodes": a.env_probe,
                                 **env_probe(cfg, a.env_probe, a.probe_horizon)}
        if a.steer_probe:
            cfg = yaml.safe_load(RunDir(a.run).config.read_text()) or {}
            summ["steer_probe"] = steer_summary(model, cfg, a.steer_probe, a.steer_horizon)
    if latent is not None:
        summ["latent_probe"] = latent
    (a.out / "summary.json").write_text(json.dumps(summ, indent=2) + "\n")
    json.dump(summ, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
