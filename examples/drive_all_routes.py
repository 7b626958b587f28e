"""Drive every route of every town with the privileged route follower and write a summary.

    python examples/drive_all_routes.py --out runs/demo
    python examples/drive_all_routes.py --out runs/traffic --traffic-density 10 --pedestrians 20

Writes ``summary.json`` (one record per route plus totals) and ``summary.md`` (a table) to
``--out`` and prints the table. Both files are written to a temporary name and renamed, so a
crashed run leaves no half-written summary.
"""
import argparse
import json
import os
import sys
import tempfile
import time

import gymnasium as gym

import town_gym  # noqa: F401  (registers the envs)
from town_gym.towns import TOWN_NAMES
from town_gym.vehicle.follower import RouteFollower


def drive(env, route, follower, seed=0):
    env.reset(seed=seed, options={"route": route})
    follower.reset()
    raw = env.unwrapped
    off_road_steps = wrong_lane_steps = 0
    while True:
        _, _, terminated, truncated, info = env.step(follower.act(raw))
        off_road_steps += info["off_road"]
        wrong_lane_steps += info["wrong_lane"]
        if terminated or truncated:
            break
    ep = info["episode_metrics"]
    return {
        "town": ep["town"], "route": route, "tags": list(raw.route.tags),
        "success": bool(ep["success"]), "termination": ep["termination"],
        "route_length_m": round(raw.route.length, 2), "distance_m": round(ep["distance_m"], 2),
        "steps": ep["steps"], "mean_speed_kmh": round(ep["mean_speed_kmh"], 2),
        "collisions": ep["collisions"], "lane_invasions": ep["lane_invasions"],
        "mean_off_center_m": round(ep["mean_off_center_m"], 3),
        "mean_heading_error_rad": round(ep["mean_heading_error"], 4),
        "off_road_steps": off_road_steps, "wrong_lane_steps": wrong_lane_steps,
        "return": round(ep["return"], 1),
    }


def markdown(records):
    lines = [
        "| town | route | success | termination | distance (m) | steps | mean speed (km/h) | invasions "
        "| off-center (m) | collisions |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in records:
        lines.append(
            f"| {r['town']} | {r['route']} | {'yes' if r['success'] else 'no'} | {r['termination']} | "
            f"{r['distance_m']:.1f} | {r['steps']} | {r['mean_speed_kmh']:.1f} | {r['lane_invasions']} | "
            f"{r['mean_off_center_m']:.3f} | {r['collisions']} |"
        )
    n_ok = sum(r["success"] for r in records)
    lines.append("")
    lines.append(f"{n_ok} of {len(records)} routes completed by the privileged route follower.")
    return "\n".join(lines) + "\n"


def write_atomic(path, text):
    d = os.path.dirname(path)
    fd, tmp = tempfile.mkstemp(dir=d, prefix=".tmp-", suffix=os.path.basename(path))
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def main(argv=None):
    p = argparse.ArgumentParser(description="Drive every route with the route follower; write a summary.")
    p.add_argument("--out", required=True, help="output folder (created if needed)")
    p.add_argument("--towns", nargs="*", default=None, help="towns to drive (default: all four)")
    p.add_argument("--traffic-density", type=float, default=0.0,
                   help="other vehicles per km of lane (default 0: none, the paper's setting)")
    p.add_argument("--pedestrians", type=float, default=0.0,
                   help="walkers per km of sidewalk (default 0: none)")
    p.add_argument("--seed", type=int, default=0, help="reset seed of every route (traffic draws from it)")
    p.add_argument("--observation", default="camera", help="observation type (state is the fastest)")
    args = p.parse_args(argv)
    towns = args.towns if args.towns else list(TOWN_NAMES)
    unknown = [t for t in towns if t not in TOWN_NAMES]
    if unknown:
        p.error(f"unknown town(s) {unknown}; valid towns: {list(TOWN_NAMES)}")
    os.makedirs(args.out, exist_ok=True)
    follower = RouteFollower()
    records = []
    t0 = time.perf_counter()
    for town in towns:
        env = gym.make(f"TownGym/{town}-v0", traffic_density=args.traffic_density,
                       pedestrians=args.pedestrians, observation=args.observation)
        env.reset(seed=args.seed)
        for route in sorted(env.unwrapped.town.routes):
            records.append(drive(env, route, follower, args.seed))
        env.close()
    elapsed = time.perf_counter() - t0
    summary = {
        "driver": "town_gym.vehicle.follower.RouteFollower (privileged)",
        "traffic_density": args.traffic_density, "pedestrians": args.pedestrians, "seed": args.seed,
        "routes": records,
        "n_routes": len(records),
        "n_success": sum(r["success"] for r in records),
        "total_distance_m": round(sum(r["distance_m"] for r in records), 1),
        "wall_time_s": round(elapsed, 2),
    }
    table = markdown(records)
    write_atomic(os.path.join(args.out, "summary.json"), json.dumps(summary, indent=2) + "\n")
    write_atomic(os.path.join(args.out, "summary.md"), "# Route follower on every route\n\n" + table)
    print(table, end="")
    print(f"wrote {os.path.join(args.out, 'summary.json')} and summary.md ({elapsed:.1f} s)")
    return 0 if summary["n_success"] == len(records) else 1


if __name__ == "__main__":
    sys.exit(main())
