"""Write docs/images/map_Town03.png ... map_Town06.png: each town with its six routes, north up.

Usage: python examples/plot_town_maps.py [--out docs/images] [--towns Town05 Town06]
"""

import argparse
from pathlib import Path

from town_gym.town_map import plot_town_map
from town_gym.towns import TOWN_NAMES, get_town


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default="docs/images", help="output folder")
    parser.add_argument("--towns", nargs="*", default=list(TOWN_NAMES), help="towns to draw")
    parser.add_argument("--dpi", type=int, default=150)
    args = parser.parse_args()
    import matplotlib.pyplot as plt

    for name in args.towns:
        town = get_town(name)
        path = Path(args.out) / f"map_{name}.png"
        fig = plot_town_map(town, path, dpi=args.dpi)
        plt.close(fig)
        print(f"wrote {path} ({len(town.lane_ids)} lanes)")


if __name__ == "__main__":
    main()
