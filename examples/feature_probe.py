"""What a model-free camera agent's CNN features know of the car's situation (a control for the latent probe).

``examples/dreamer_diagnostics.py RUN --latent-probe N`` reads the lateral offset, heading error
and speed out of a Dreamer world model's state with linear (ridge) readouts. This script asks
the same of an SB3 agent that drives from the camera (``zoo:ppo_camera_carla`` or a run
directory's checkpoint): it drives N source-town episodes from the same perturbed starts
(0.7 m and 0.3 rad of start noise; the agent's own sampled actions, with held random ones mixed
in at the same rate), records the policy's CNN features of each frame and the ``info`` values
that came with it, fits the readouts on the even-indexed episodes and prints their R^2 on the
odd ones (frames more than 2 m off the path left out, as the latent probe does).

    .venv/bin/python examples/feature_probe.py zoo:ppo_camera_carla --episodes 96
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

from cli import environment, zoo
from dreamer_plugin.diagnostics import LATENT_QUANTITIES, MAX_OFFSET, linear_readout, r2

sys.path.insert(0, str(Path(__file__).parent))
from dreamer_diagnostics import PROBE_START_NOISE  # noqa: E402  (the latent probe's starts)


def features(model, obs) -> np.ndarray:
    """The policy's (actor's) CNN features of one frame."""
    with torch.no_grad():
        t, _ = model.policy.obs_to_tensor(obs)
        return model.policy.extract_features(t, model.policy.pi_features_extractor)[0].float().cpu().numpy()


def drive(model, env_kwargs: dict, episodes: int, max_steps: int, explore: float, hold: int) -> list:
    """Per episode, the (features, quantities) of each frame within ``MAX_OFFSET`` of the path."""
    rng = np.random.default_rng(0)
    out = []
    for seed in range(episodes):
        env = environment.make_env(environment.SOURCE_ENV_ID, env_kwargs)
        obs, _ = env.reset(seed=seed)
        rows, held, held_for = [], 0, 0
        for _ in range(max_steps):
            if held_for == 0 and rng.random() < explore:
                held, held_for = int(rng.integers(env.action_space.n)), hold
            if held_for > 0:
                action, held_for = held, held_for - 1
            else:
                action = int(model.predict(obs, deterministic=False)[0])
            obs, _, term, trunc, info = env.step(action)
            q = np.array([float(info[k]) for k in LATENT_QUANTITIES])
            if not (term or trunc) and abs(q[0]) <= MAX_OFFSET:
                rows.append((features(model, obs), q))
            if term or trunc:
                break
        env.close()
        out.append(rows)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("agent", help="zoo:NAME of an SB3 camera agent")
    p.add_argument("--episodes", type=int, default=96)
    p.add_argument("--max-steps", type=int, default=60)
    a = p.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    try:
        entry = zoo.get(a.agent)
        model = zoo.load(a.agent, device="cpu")
    except zoo.ZooError as e:
        raise SystemExit(str(e)) from None
    if not hasattr(getattr(model, "policy", None), "pi_features_extractor"):
        raise SystemExit(f"{a.agent}: not an SB3 actor-critic agent; for a Dreamer agent use "
                         "examples/dreamer_diagnostics.py --latent-probe")
    env_kwargs = {**entry.env_settings(), **PROBE_START_NOISE}
    eps = drive(model, env_kwargs, a.episodes, a.max_steps, explore=0.1, hold=5)
    train = [r for e in eps[0::2] for r in e]
    test = [r for e in eps[1::2] for r in e]
    if len(train) < 8 or len(test) < 8:
        raise SystemExit(f"{a.agent}: {len(train)} and {len(test)} frames on the road; give more --episodes")
    read = linear_readout(np.array([f for f, _ in train]), np.array([q for _, q in train]))
    score = r2(np.array([q for _, q in test]), read(np.array([f for f, _ in test])))
    print(json.dumps({"agent": a.agent, "samples": {"train": len(train), "test": len(test)},
                      "features": dict(zip(LATENT_QUANTITIES, map(float, score), strict=True))}, indent=2))


if __name__ == "__main__":
    main()
