"""Write docs/images/map_Town03.png ... map_Town06.png: each town with its six routes, north up.

Each route is drawn in its colour from a start arrow (labelled with its name) to a goal dot; a
legend lists every route's length, largest heading change and tags.

Usage: python examples/plot_town_maps.py [--out docs/images] [--towns Town05 Town06]
"""

import argparse
from pathlib import Path

from matplotlib.lines import Line2D

from town_gym.routes import route_turn_deg
from town_gym.towns import TOWN_NAMES, get_town
from town_gym.views.map_plot import ROUTE_COLOURS, plot_town_map


def legend_handles(town):
    """One legend entry per route: colour, name, length, turn and tags."""
    return [
        Line2D([], [], color=ROUTE_COLOURS[k % len(ROUTE_COLOURS)], lw=2.2,
               label=f"{name}: {r.length:.0f} m, {route_turn_deg(r):.0f} deg, {', '.join(r.tags)}")
        for k, (name, r) in enumerate(sorted(town.routes.items()))
    ]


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
        fig = plot_town_map(town, None, dpi=args.dpi)
        fig.axes[0].legend(handles=legend_handles(town), loc="upper center", bbox_to_anchor=(0.5, -0.09),
                           ncol=2, fontsize=7, frameon=False)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=args.dpi, bbox_inches="tight")
        plt.close(fig)
        print(f"wrote {path} ({len(town.lane_ids)} lanes)")


if __name__ == "__main__":
    main()
