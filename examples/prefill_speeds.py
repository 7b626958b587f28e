"""How fast the learner's random prefill moves the car: uniform per step, or each action held.

For each hold length, a ``DreamerV3`` (``debug`` size, on the state vector, which the reward does
not depend on) runs its own prefill (``prefill=steps``, ``prefill_hold=hold``, no updates) on
CARLA's source towns; a wrapper records what the environment reports. Prints the mean and
90th-percentile speed, the share of steps above 3 m/s, the mean reward per step and how the
episodes ended (docs/dreamer.md, "Camera driving check").

    .venv/bin/python examples/prefill_speeds.py --holds 1 10 20 40
    .venv/bin/python examples/prefill_speeds.py --action-repeat 4 --holds 1 5

With ``--action-repeat N`` every call of ``step`` holds its action for N control steps
(``env.action_repeat``); a hold of h then holds each prefill action for h x N control steps, and
``--steps`` counts calls of ``step``.
"""

from __future__ import annotations

import argparse
from collections import Counter

import gymnasium as gym
import numpy as np

import town_gym  # noqa: F401  (registers the envs)
from dreamer_plugin import DreamerV3


class Record(gym.Wrapper):
    """Keeps every step's speed and reward and every episode's termination mode."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.speeds: list[float] = []
        self.rewards: list[float] = []
        self.ends: Counter = Counter()

    def step(self, action):
        obs, r, terminated, truncated, info = self.env.step(action)
        self.speeds.append(info["speed_kmh"])
        self.rewards.append(float(r))
        if terminated or truncated:
            self.ends[info["termination"]] += 1
        return obs, r, terminated, truncated, info


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--holds", type=int, nargs="+", default=[1, 10, 20, 40])
    p.add_argument("--steps", type=int, default=6000)
    p.add_argument("--map", default="carla")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--action-repeat", type=int, default=1)
    a = p.parse_args()
    for hold in a.holds:
        env = Record(gym.make("TownGym/SourceTowns-v0", observation="state", map=a.map,
                              action_repeat=a.action_repeat))
        agent = DreamerV3(
            "MlpPolicy", env, seed=a.seed, size="debug", prefill=a.steps, prefill_hold=hold, train_ratio=0
        )
        agent.learn(a.steps)
        v = np.array(env.speeds)
        print(
            f"hold {hold:3d}: speed mean {v.mean():5.1f} km/h, p90 {np.percentile(v, 90):5.1f}, "
            f"above 3 m/s {np.mean(v > 10.8):.1%}, reward/step {np.mean(env.rewards):6.1f}, "
            f"episodes {sum(env.ends.values())} ({dict(env.ends)})",
            flush=True,
        )


if __name__ == "__main__":
    main()
