"""How fast random prefill actions move the car: uniform per step, or each held for n steps.

For each hold length, 6,000 env steps of uniformly random actions over the paper's 147 (each
drawn action held for ``hold`` steps, a fresh one at every episode start, as
``DreamerConfig.prefill_hold`` does) on CARLA's source towns; prints the mean and 90th-percentile
speed, the share of steps above 3 m/s, the mean reward per step and how the episodes ended
(docs/dreamer.md, "Camera driving check").

    .venv/bin/python examples/prefill_speeds.py --holds 1 10 20 40
"""

from __future__ import annotations

import argparse
from collections import Counter

import gymnasium as gym
import numpy as np

import town_gym  # noqa: F401  (registers the envs)
from town_gym.vehicle.actions import N_ACTIONS


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--holds", type=int, nargs="+", default=[1, 10, 20, 40])
    p.add_argument("--steps", type=int, default=6000)
    p.add_argument("--map", default="carla")
    a = p.parse_args()
    env = gym.make("TownGym/SourceTowns-v0", observation="state", map=a.map)
    for hold in a.holds:
        rng = np.random.default_rng(0)
        env.reset(seed=1)
        speeds, rewards, ends, age, action = [], [], Counter(), hold, 0
        for _ in range(a.steps):
            if age >= hold:
                action, age = int(rng.integers(N_ACTIONS)), 0
            age += 1
            _, r, terminated, truncated, info = env.step(action)
            speeds.append(info["speed_kmh"])
            rewards.append(r)
            if terminated or truncated:
                ends[info["termination"]] += 1
                env.reset()
                age = hold  # a fresh action at every episode start
        v = np.array(speeds)
        print(
            f"hold {hold:3d}: speed mean {v.mean():5.1f} km/h, p90 {np.percentile(v, 90):5.1f}, "
            f"above 3 m/s {np.mean(v > 10.8):.1%}, reward/step {np.mean(rewards):6.1f}, "
            f"episodes {sum(ends.values())} ({dict(ends)})"
        )


if __name__ == "__main__":
    main()
