"""Env steps per second with traffic at three densities beside traffic off, state and camera observation.

The route follower drives (only the env's ``step`` and ``reset`` are timed, not the follower);
the settings are measured in interleaved rounds of ``--chunk`` steps, so that a change of the
machine's load hits all of them alike, and each rate is also given as a ratio to traffic off and
per second of the process's CPU time (less sensitive to other load on the machine).
Pedestrians are off unless ``--pedestrians`` is given. Prints a Markdown table and the load.
After the warm-up the objects built so far (towns, lane indexes, caches) are moved out of the
garbage collector's way (``gc.freeze``): otherwise one full collection of that heap (about 0.2 s
with two towns) lands in whichever cell happens to trigger it and moves its rate by more than the
effects measured.

``--baseline CHECKOUT`` compares this checkout with another one (e.g. ``/work/main``) side by
side: two worker processes, one importing ``town_gym`` from each checkout, run the same settings
with the same seeds in alternating rounds of ``--chunk`` steps (one process at a time, which one
goes first alternating, so the machine's load hits both alike). The table then gives, per town,
observation and density, the traffic's cost per step (CPU time per step minus traffic off's, in
microseconds) in both and its ratio, baseline over this checkout; and the same ratio from the
median over the rounds of each setting's CPU time per step (less moved by a burst of other load
in one round, but it leaves out most rounds with an episode reset).

    python bench/traffic_speed.py [--steps 3000] [--towns Town05 Town03] [--densities 5 10 20]
    python bench/traffic_speed.py --baseline /work/main --observations state
"""
import argparse
import gc
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time

from town_gym.env import TownDrivingEnv
from town_gym.road_users.traffic import SPAWN_RADIUS
from town_gym.vehicle.follower import RouteFollower


class Runner:
    """One env driven by the follower over its town's routes, timed step by step."""

    def __init__(self, town, observation, density, pedestrians):
        self.env = TownDrivingEnv(towns=(town,), observation=observation, map="builtin",  # CarlaTownNN: real
                                  traffic_density=density, pedestrians=pedestrians)
        self.follower = RouteFollower()
        self.env.reset(seed=0)  # builds the town outside the timing
        self.routes = sorted(self.env.town.routes)
        self.k = 0
        self.timed = 0.0
        self.cpu = 0.0
        self.steps = 0
        self.near = 0
        self._reset()

    def _reset(self):
        t0, c0 = time.perf_counter(), time.process_time()
        self.env.reset(seed=self.k, options={"route": self.routes[self.k % len(self.routes)]})
        self.timed += time.perf_counter() - t0
        self.cpu += time.process_time() - c0
        self.follower.reset()
        self.k += 1

    def run(self, n):
        env = self.env
        for _ in range(n):
            a = self.follower.act(env)
            t0, c0 = time.perf_counter(), time.process_time()
            _, _, term, trunc, _ = env.step(a)
            self.timed += time.perf_counter() - t0
            self.cpu += time.process_time() - c0
            self.steps += 1
            ego = env.ego
            self.near += sum(math.hypot(v.x - ego.x, v.y - ego.y) <= SPAWN_RADIUS for v in env.vehicles)
            if term or trunc:
                self._reset()


def worker(args):
    """Serve ``run`` requests on stdin: one round of every runner, cumulative figures on stdout."""
    runners = [(town, obs, d, Runner(town, obs, d, args.pedestrians if d > 0 else 0.0))
               for town in args.towns for obs in args.observations for d in [0.0, *args.densities]]
    for *_, r in runners:  # warm-up: kernels, rasters, caches
        r.run(200)
        r.timed = r.cpu = 0.0
        r.steps = r.near = 0
    gc.collect()
    gc.freeze()
    print("ready", flush=True)
    for line in sys.stdin:
        n = int(line)
        if n <= 0:
            break
        for *_, r in runners:
            r.run(n)
        print(json.dumps([[town, obs, d, r.steps, r.timed, r.cpu, r.near] for town, obs, d, r in runners]),
              flush=True)


def compare(args):
    """Run this checkout and ``args.baseline`` side by side (see the module doc); print the table."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    base = os.path.abspath(args.baseline)
    if not os.path.isdir(os.path.join(base, "town_gym")):
        sys.exit(f"--baseline {args.baseline}: no town_gym package there; give a checkout of town-gym")
    cmd = [sys.executable, os.path.abspath(__file__), "--worker", "--pedestrians", str(args.pedestrians),
           "--towns", *args.towns, "--observations", *args.observations,
           "--densities", *(str(d) for d in args.densities)]
    procs = {}
    for name, root in (("baseline", base), ("this", here)):
        env = dict(os.environ, PYTHONPATH=root)
        procs[name] = subprocess.Popen(cmd, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                       cwd=root)
    for name, proc in procs.items():
        if proc.stdout.readline().strip() != "ready":
            sys.exit(f"the {name} worker did not start (see its error above)")
    last = {name: None for name in procs}
    rounds: dict = {name: [] for name in procs}  # per round and setting: CPU s per step
    done = 0
    while done < args.steps:
        order = list(procs) if (done // args.chunk) % 2 == 0 else list(procs)[::-1]  # first: alternates
        for name in order:
            proc = procs[name]
            proc.stdin.write(f"{args.chunk}\n")
            proc.stdin.flush()
            now = json.loads(proc.stdout.readline())
            prev = last[name] or [[0, 0, 0, 0, 0.0, 0.0, 0] for _ in now]
            rounds[name].append([(c[5] - p[5]) / (c[3] - p[3]) for c, p in zip(now, prev, strict=True)])
            last[name] = now
        done += args.chunk
    for proc in procs.values():
        proc.stdin.write("0\n")
        proc.stdin.close()
        proc.wait()
    print("| town | observation | traffic (veh/km) | vehicles within 80 m | baseline steps per CPU-s | this "
          "| traffic cost per step, baseline (us) | this (us) | ratio baseline / this "
          "| ratio of the rounds' medians |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    off = {}
    for k, (b, h) in enumerate(zip(last["baseline"], last["this"], strict=True)):
        town, obs, d = b[0], b[1], b[2]
        per_b, per_h = b[5] / b[3], h[5] / h[3]  # CPU s per step
        med_b = statistics.median(r[k] for r in rounds["baseline"])
        med_h = statistics.median(r[k] for r in rounds["this"])
        if d == 0.0:
            off[(town, obs)] = (per_b, per_h, med_b, med_h)
            cost = "- | - | - | -"
        else:
            ob, oh, omb, omh = off[(town, obs)]
            cb, ch = (per_b - ob) * 1e6, (per_h - oh) * 1e6
            cost = f"{cb:.0f} | {ch:.0f} | {cb / ch:.2f} | {(med_b - omb) / (med_h - omh):.2f}"
        near = h[6] / h[3]
        print(f"| {town} | {obs} | {d:g} | {near:.1f} | {1 / per_b:,.0f} | {1 / per_h:,.0f} | {cost} |",
              flush=True)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=3000, help="timed steps per town, observation and density")
    p.add_argument("--chunk", type=int, default=250, help="steps per setting and round")
    p.add_argument("--towns", nargs="*", default=["Town05", "Town03"], help="towns")
    p.add_argument("--densities", nargs=3, type=float, default=[5.0, 10.0, 20.0],
                   help="three traffic densities, vehicles per km of lane")
    p.add_argument("--pedestrians", type=float, default=0.0, help="walkers per km of sidewalk")
    p.add_argument("--observations", nargs="*", default=["state", "camera"], help="observation types")
    p.add_argument("--baseline", default=None,
                   help="another checkout of town-gym to compare with side by side (see the module doc)")
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.worker:
        worker(args)
        return
    densities = [0.0, *args.densities]
    print(f"# env steps/s with traffic ({platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}, {args.steps} steps per cell, "
          f"pedestrians {args.pedestrians:g}/km, "
          f"load {os.getloadavg()[0]:.1f} at start)\n")
    if args.baseline is not None:
        print(f"baseline: {os.path.abspath(args.baseline)}\n")
        compare(args)
        print(f"\nload {os.getloadavg()[0]:.1f} at the end")
        return
    print("| town | observation | traffic (veh/km) | vehicles within 80 m (mean) | steps/s | ratio to off "
          "| steps per CPU-s | ratio to off (CPU) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for town in args.towns:
        for obs in args.observations:
            runners = [Runner(town, obs, d, args.pedestrians if d > 0 else 0.0) for d in densities]
            for r in runners:  # warm-up: kernels, rasters, caches
                r.run(200)
                r.timed = r.cpu = 0.0
                r.steps = r.near = 0
            gc.collect()
            gc.freeze()
            while runners[0].steps < args.steps:
                for r in runners:
                    r.run(args.chunk)
            base = runners[0].steps / runners[0].timed
            base_cpu = runners[0].steps / runners[0].cpu
            for d, r in zip(densities, runners, strict=True):
                rate, cpu = r.steps / r.timed, r.steps / r.cpu
                near = r.near / r.steps
                cells = (f"| {town} | {obs} | {d:g} | {near:.1f} | {rate:,.0f} | {rate / base:.2f} "
                         f"| {cpu:,.0f} | {cpu / base_cpu:.2f} |")
                print(cells, flush=True)
    print(f"\nload {os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()
