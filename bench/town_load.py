"""Cost of a fresh process on the real towns: making and resetting an env, and 4 subprocess workers.

    python bench/town_load.py [--rounds 3] [--workers 4]

1. **Make and reset, beside a built-in town.** Each round is a fresh Python process that imports
   town_gym, warms up on Town03 of both maps (imports, compiled kernels, route code), then makes and
   resets Town05 on one map and then on the other (the order alternates between rounds), timing
   ``gym.make`` + the first ``reset`` in CPU seconds of the process (and wall seconds), with the
   ``state`` and the ``camera`` observation. The real town comes from a warm disk cache (built
   before the first round); prints the median of each and the ratio real / built-in.
2. **A SubprocVecEnv of N workers on an empty cache.** Each worker makes the source-town env and
   resets into Town05 and Town06 (the real ones); the conversions counted from the workers' log
   lines should be 2 (each town once per machine), not 2 N. Prints the count and the wall time.

Load (``uptime``) is printed before and after: on a shared machine only the ratios mean much.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_ROUND = r"""
import json, sys, time
import gymnasium as gym
import town_gym
order, obs = sys.argv[1].split(","), sys.argv[2]
for m in ("builtin", "carla"):  # warm-up: imports, kernels, route code of both maps
    e = gym.make("TownGym/Town03-v0", map=m, observation=obs)
    e.reset(seed=0)
    e.close()
out = {}
for m in order:
    t0, w0 = time.process_time(), time.perf_counter()
    e = gym.make("TownGym/Town05-v0", map=m, observation=obs)
    e.reset(seed=0)
    out[m] = (time.process_time() - t0, time.perf_counter() - w0)
    e.close()
print(json.dumps(out))
"""


def uptime() -> str:
    """The machine's load averages."""
    return "load " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def make_and_reset(rounds: int) -> None:
    """Part 1: make + first reset of Town05, built-in against real, in fresh processes."""
    subprocess.run([sys.executable, "-c", "from town_gym.towns import get_town; get_town('CarlaTown05'); "
                    "get_town('CarlaTown03')"], check=True)  # the warm cache
    for obs in ("state", "camera"):
        cpu: dict[str, list[float]] = {"builtin": [], "carla": []}
        wall: dict[str, list[float]] = {"builtin": [], "carla": []}
        for r in range(rounds):
            order = "builtin,carla" if r % 2 == 0 else "carla,builtin"
            res = subprocess.run([sys.executable, "-c", _ROUND, order, obs], check=True, capture_output=True,
                                 text=True)
            got = json.loads(res.stdout.strip().splitlines()[-1])
            for m, (c, w) in got.items():
                cpu[m].append(c)
                wall[m].append(w)
        b, c = statistics.median(cpu["builtin"]), statistics.median(cpu["carla"])
        bw, cw = statistics.median(wall["builtin"]), statistics.median(wall["carla"])
        print(f"make + reset Town05, {obs:6s}: built-in {b:.3f} s CPU ({bw:.3f} s wall), "
              f"real {c:.3f} s CPU ({cw:.3f} s wall), real / built-in {c / b:.2f} CPU, {cw / bw:.2f} wall "
              f"(median of {rounds})")


def _worker_factory(log_file: str):
    def make():
        import gymnasium as gym

        import town_gym  # noqa: F401

        handler = logging.FileHandler(log_file)
        logging.getLogger("town_gym.towns.opendrive.carla_towns").addHandler(handler)
        logging.getLogger("town_gym.towns.opendrive.carla_towns").setLevel(logging.INFO)
        env = gym.make("TownGym/SourceTowns-v0", observation="state")
        for town in ("Town05", "Town06"):
            env.reset(seed=0, options={"town": town})
        return env

    return make


def subproc_workers(n: int) -> None:
    """Part 2: N SubprocVecEnv workers on an empty cache; count the conversions."""
    from stable_baselines3.common.vec_env import SubprocVecEnv

    with tempfile.TemporaryDirectory() as tmp:
        os.environ["TOWN_GYM_CACHE"] = tmp  # the workers inherit it
        log_file = str(Path(tmp) / "workers.log")
        t0 = time.perf_counter()
        venv = SubprocVecEnv([_worker_factory(log_file) for _ in range(n)], start_method="spawn")
        venv.close()
        wall = time.perf_counter() - t0
        lines = Path(log_file).read_text().splitlines() if Path(log_file).is_file() else []
        builds = [ln for ln in lines if "converting" in ln]
        towns = sorted({ln.split(":")[0] for ln in builds})
        print(f"SubprocVecEnv of {n} workers, empty cache, each resets into Town05 and Town06: "
              f"{len(builds)} conversions ({', '.join(towns)}), {wall:.1f} s wall")


def main() -> None:  # noqa: D103
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--workers", type=int, default=4)
    args = ap.parse_args()
    print(uptime())
    make_and_reset(args.rounds)
    print(uptime())
    subproc_workers(args.workers)
    print(uptime())


if __name__ == "__main__":
    main()
