"""Env steps per second with the state observation, one process, per town.

Two drivers: uniformly random actions (resets are part of the measured loop; the rate is also
given per second of the process's CPU time, which is less sensitive to other load on the
machine) and the privileged route follower (full routes; only the env's ``step`` and ``reset``
are timed, not the follower). The env is the one ``gym.make`` returns (with Gymnasium's
wrappers). Prints a Markdown table.

    python bench/env_speed.py [--steps 20000] [--towns Town05 CarlaTown05]

``Town03`` ... ``Town06`` are the built-in towns here (``map="builtin"``), ``CarlaTown03`` ... the
real ones (the default map of the ids); by default both, each real town beside its namesake.
"""
import argparse
import platform
import time

import gymnasium as gym
import numpy as np

import town_gym  # noqa: F401
from town_gym.towns import TOWN_NAMES
from town_gym.vehicle.follower import RouteFollower


def random_rate(env, steps, seed=0):
    rng = np.random.default_rng(seed)
    actions = rng.integers(0, 147, size=steps).tolist()
    env.reset(seed=seed)
    episodes = 0
    t0 = time.perf_counter()
    c0 = time.process_time()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
            episodes += 1
    return steps / (time.perf_counter() - t0), steps / (time.process_time() - c0), episodes


def follower_rate(env, steps):
    follower = RouteFollower()
    raw = env.unwrapped
    routes = sorted(raw.town.routes)
    timed = 0.0
    n = 0
    k = 0
    while n < steps:
        t0 = time.perf_counter()
        env.reset(options={"route": routes[k % len(routes)]})
        timed += time.perf_counter() - t0
        follower.reset()
        k += 1
        while n < steps:
            a = follower.act(raw)
            t0 = time.perf_counter()
            _, _, term, trunc, _ = env.step(a)
            timed += time.perf_counter() - t0
            n += 1
            if term or trunc:
                break
    return n / timed, k


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=20000, help="steps per town and driver")
    p.add_argument("--towns", nargs="*", default=None, help="towns (default: the four of both maps)")
    args = p.parse_args()
    towns = args.towns or [t for b in TOWN_NAMES for t in (b, f"Carla{b}")]
    print(f"# env steps/s, state observation, one process ({platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}, {args.steps} steps per cell)\n")
    print("| town | lanes | random (steps/s) | random (steps per CPU-s) | episodes | follower (steps/s) "
          "| episodes |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for t in towns:
        env = gym.make(f"TownGym/{t}-v0", observation="state", map="builtin")  # CarlaTownNN: real anyway
        env.reset(seed=0)  # builds the town outside the timing
        random_rate(env, 2000)  # warm-up (numba kernels, caches)
        r_rate, r_cpu, r_eps = random_rate(env, args.steps)
        f_rate, f_eps = follower_rate(env, args.steps)
        lanes = len(env.unwrapped.town.lane_ids)
        print(f"| {t} | {lanes} | {r_rate:,.0f} | {r_cpu:,.0f} | {r_eps} | {f_rate:,.0f} | {f_eps} |",
              flush=True)
        env.close()


if __name__ == "__main__":
    main()
