"""Env and camera steps per second on the real CARLA towns, side by side with the built-in towns.

    python bench/carla_town_speed.py [--steps 3000] [--camera-steps 1000] [--rounds 2]

For each pair (built-in ``Town0N``, real ``CarlaTown0N``; the real Town01, Town02 and Town07 are
paired with the built-in Town05) the same loop runs on both in one process, alternating which goes
first each round: uniformly random actions (seeded), resets inside the timed loop, with the
``state`` observation (env speed) and the default 128 x 128 ``camera`` observation. Prints the
median steps per CPU second of each and the ratio real / built-in, with ``uptime`` before and after:
on a shared machine only the ratios mean much. Towns, rasters and kernels are built and warmed
before timing.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from town_gym.env import TownDrivingEnv

PAIRS = [
    ("Town03", "CarlaTown03"),
    ("Town04", "CarlaTown04"),
    ("Town05", "CarlaTown05"),
    ("Town06", "CarlaTown06"),
    ("Town05", "CarlaTown01"),
    ("Town05", "CarlaTown02"),
    ("Town05", "CarlaTown07"),
]


def rate(env: TownDrivingEnv, steps: int, seed: int = 0) -> float:
    """Random-action steps per CPU second of this process, resets included.

    CPU time, not the wall clock: on a shared machine the wall clock counts other jobs' time too.
    """
    rng = np.random.default_rng(seed)
    actions = rng.integers(147, size=steps).tolist()
    env.reset(seed=seed)
    t0 = time.process_time()
    for a in actions:
        _, _, te, tr, _ = env.step(a)
        if te or tr:
            env.reset()
    return steps / (time.process_time() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--steps", type=int, default=3000, help="timed state-observation steps per town and round"
    )
    ap.add_argument("--camera-steps", type=int, default=1000, help="timed camera steps per town and round")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--pairs", nargs="*", default=None, help="real towns to measure (default: all seven)")
    args = ap.parse_args()
    pairs = [p for p in PAIRS if args.pairs is None or p[1] in args.pairs]
    print(f"uptime before: {os.popen('uptime').read().strip()}")
    print(
        "| real town | built-in town | lanes real / built-in | state steps/CPU-s real | built-in | ratio "
        "| camera steps/CPU-s real | built-in | ratio |"
    )
    print("| --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for builtin, real in pairs:
        envs = {
            (t, obs): TownDrivingEnv(towns=(t,), observation=obs, map="builtin")  # CarlaTownNN: real
            for t in (builtin, real)
            for obs in ("state", "camera")
        }
        for env in envs.values():  # build towns and rasters, compile kernels
            rate(env, 50)
        got: dict = {k: [] for k in envs}
        for r in range(args.rounds):
            order = (builtin, real) if r % 2 == 0 else (real, builtin)
            for obs, n in (("state", args.steps), ("camera", args.camera_steps)):
                for t in order:
                    got[(t, obs)].append(rate(envs[(t, obs)], n, seed=r))
        med = {k: statistics.median(v) for k, v in got.items()}
        lanes = f"{len(envs[(real, 'state')].town.lane_ids)} / {len(envs[(builtin, 'state')].town.lane_ids)}"
        print(
            f"| {real} | {builtin} | {lanes} | {med[(real, 'state')]:,.0f} | {med[(builtin, 'state')]:,.0f} "
            f"| {med[(real, 'state')] / med[(builtin, 'state')]:.2f} | {med[(real, 'camera')]:,.0f} "
            f"| {med[(builtin, 'camera')]:,.0f} | {med[(real, 'camera')] / med[(builtin, 'camera')]:.2f} |",
            flush=True,
        )
        for env in envs.values():
            env.close()
    print(f"uptime after: {os.popen('uptime').read().strip()}")


if __name__ == "__main__":
    main()
