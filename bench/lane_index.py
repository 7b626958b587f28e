"""Lane look-up speed per town: the grid index against highway-env's full scan.

Prints, per town: lane count, town build time (from scratch, routes included), and the time per
call of ``Town.lanes_at``, ``Town.locate``, ``Town.closest_lane`` (with and without heading) and
highway-env's ``RoadNetwork.get_closest_lane_index`` on the same points. Two point sets: points along
the six routes with a random lateral offset of up to 3 m (what the environment asks while driving),
and points drawn uniformly over the town's bounding box (many far off the road). Figures only, no
assertions.

Usage: python bench/lane_index.py [--towns Town05 ...] [--points 4000] [--hwenv-points 200]
"""

import argparse
import time

import numpy as np

from town_gym.road.town import Town  # noqa: F401  (loads highway-env before the first timed build)
from town_gym.towns import TOWN_NAMES, build_town, get_town


def per_call_us(fn, pts, repeat=3):
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        for x, y in pts:
            fn(x, y)
        best = min(best, (time.perf_counter() - t) / len(pts))
    return best * 1e6


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--towns", nargs="*", default=list(TOWN_NAMES))
    ap.add_argument("--points", type=int, default=4000)
    ap.add_argument("--hwenv-points", type=int, default=200)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    print(
        f"{'town':7} {'lanes':>5} {'build s':>7} | {'points':7} {'lanes_at':>9} {'locate':>8} "
        f"{'closest':>8} {'closest+h':>9} {'hwenv closest':>13} {'speed-up':>8}   (us per call)"
    )
    for name in args.towns:
        t = time.perf_counter()
        build_town(name)
        build_s = time.perf_counter() - t
        town = get_town(name)
        town.lanes_at(0.0, 0.0)
        town.closest_lane(0.0, 0.0, 0.0)  # compile / load the kernels
        path = np.concatenate([r.path for r in town.routes.values()])
        idx = rng.integers(0, len(path), args.points)
        on_road = path[idx] + rng.uniform(-3, 3, size=(args.points, 2))
        xmin, ymin, xmax, ymax = town.bounds
        anywhere = rng.uniform([xmin, ymin], [xmax, ymax], size=(args.points, 2))
        for label, pts in (("route", on_road), ("uniform", anywhere)):
            heads = rng.uniform(-np.pi, np.pi, len(pts))
            it = iter(heads)
            t_at = per_call_us(town.lanes_at, pts)
            t_loc = per_call_us(town.locate, pts)
            t_cl = per_call_us(town.closest_lane, pts)
            t_clh = per_call_us(
                lambda x, y, it=it, town=town: town.closest_lane(x, y, next(it, 0.0)), pts, repeat=1
            )
            sub = pts[: args.hwenv_points]
            net = town.network
            t0 = time.perf_counter()
            for p in sub:
                net.get_closest_lane_index(p)
            t_hw = (time.perf_counter() - t0) / len(sub) * 1e6
            print(
                f"{name:7} {len(town.lane_ids):5d} {build_s:7.2f} | {label:7} {t_at:9.1f} {t_loc:8.1f} "
                f"{t_cl:8.1f} {t_clh:9.1f} {t_hw:13.0f} {t_hw / t_cl:7.0f}x"
            )


if __name__ == "__main__":
    main()
