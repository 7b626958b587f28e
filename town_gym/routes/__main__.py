"""``python -m town_gym.routes [TOWN ...] [--write-waypoints]``: list the routes, or refresh waypoints.

Without options, validates each town's route file and prints one line per route (length, largest
heading change, tags, description). With ``--write-waypoints``, rebuilds every route from its
lanes, start and goal, ignoring the stored waypoints, and rewrites the file with fresh ones (to a
temporary file first, then renamed, so a failure leaves the file as it was).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from town_gym.atomic_write import atomic_write
from town_gym.routes import (
    ROUTE_NAMES,
    build_route,
    format_route_file,
    route_file,
    route_table,
    route_turn_deg,
)
from town_gym.towns import CARLA_TOWN_NAMES, TOWN_NAMES, check_town_name


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    parser = argparse.ArgumentParser(prog="python -m town_gym.routes", description=__doc__.splitlines()[0])
    parser.add_argument(
        "towns",
        nargs="*",
        default=list(TOWN_NAMES),
        help="towns (default: the built-in ones; real towns: CarlaTown01 ...)",
    )
    parser.add_argument("--write-waypoints", action="store_true", help="rewrite the files' waypoints")
    args = parser.parse_args(argv)
    for name in args.towns:
        try:
            check_town_name(name)
            if name in CARLA_TOWN_NAMES:  # a real town: converted from OpenDRIVE (disk cache)
                from town_gym.towns.opendrive.carla_towns import build_carla_town

                town = build_carla_town(name)
            else:
                town = importlib.import_module(f"town_gym.towns.layouts.{name.lower()}").build()
            table = route_table(name)
            missing = [r for r in ROUTE_NAMES if r not in table]
            if missing:
                raise ValueError(f"{name} routes are missing {missing}")
            check = not args.write_waypoints
            routes = {r: build_route(town, r, table[r], check_waypoints=check) for r in ROUTE_NAMES}
        except ValueError as err:
            print(f"error: {err}", file=sys.stderr)
            return 1
        if args.write_waypoints:
            path = route_file(name)
            text = format_route_file(town, routes)
            atomic_write(path, lambda f, text=text: f.write(text.encode("utf-8")))
            print(f"wrote {path}")
            continue
        for r, route in routes.items():
            print(
                f"{name} {r}: {route.length:5.1f} m, turn {route_turn_deg(route):3.0f} deg, "
                f"{', '.join(route.tags)}: {route.description}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
