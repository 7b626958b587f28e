"""Map of a whole town with its six routes, drawn with matplotlib (imported lazily), north up."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from town_gym.road.town import Town

SURFACE_COLOURS = {
    "road": "#5a5a5e",
    "sidewalk": "#b9b4a8",
    "curb": "#8f8a80",
    "grass": "#7da861",
    "median": "#9a9a8e",
    "water": "#5b8fc9",
    "plaza": "#cfc8b6",
}
STRUCTURE_COLOURS = {
    "building": "#c9896b",
    "barrier": "#e0e0e0",
    "tunnel_wall": "#6d4c41",
    "pole": "#202020",
    "pillar": "#303030",
    "wall": "#8d6e63",
}
MARKING_STYLES = {
    "broken_white": dict(color="white", lw=0.5, ls=(0, (3, 4))),
    "solid_white": dict(color="white", lw=0.6, ls="-"),
    "double_yellow": dict(color="#f2c500", lw=0.9, ls="-"),
    "solid_yellow": dict(color="#f2c500", lw=0.6, ls="-"),
    "broken_yellow": dict(color="#f2c500", lw=0.5, ls=(0, (3, 4))),
    "solid_broken_yellow": dict(color="#f2c500", lw=0.9, ls=(0, (6, 2))),
    "broken_solid_yellow": dict(color="#f2c500", lw=0.9, ls=(0, (6, 2))),
    "stop_line": dict(color="white", lw=1.2, ls="-"),
}
ROUTE_COLOURS = ("#e41a1c", "#377eb8", "#4daf4a", "#984ea3", "#ff7f00", "#a6d854")


def plot_town_map(
    town: Town,
    path: str | Path | None = None,
    *,
    routes: bool = True,
    dpi: int = 150,
    size_in: float = 10.0,
    extent: tuple[float, float, float, float] | None = None,
):
    """Draw the town: ground, buildings and walls, ceilings, markings and the routes R0-R5.

    Args:
        town: the town.
        path: write a PNG there when given.
        routes: overlay the six routes (distinct colours, labelled at their start, goal dot).
        dpi: PNG resolution, dots per inch.
        size_in: the figure's longer side, inches.
        extent: (xmin, ymin, xmax, ymax) to draw, metres (default: the whole town).

    Returns:
        The matplotlib ``Figure``.
    """
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
        from matplotlib.collections import LineCollection, PolyCollection
    except ImportError as err:  # pragma: no cover
        raise ImportError("plot_town_map needs matplotlib: pip install matplotlib") from err
    xmin, ymin, xmax, ymax = town.bounds if extent is None else extent
    pad = 10.0 if extent is None else 0.0
    w, h = xmax - xmin + 2 * pad, ymax - ymin + 2 * pad
    scale = size_in / max(w, h)
    fig, ax = plt.subplots(figsize=(w * scale + 0.4, h * scale + 0.6))
    ax.set_facecolor("#a4c28a")
    # surfaces in list order (later on top), consecutive ones of a kind in one collection
    runs: list[tuple[str, list[np.ndarray]]] = []
    for s in town.surfaces:
        if runs and runs[-1][0] == s.kind:
            runs[-1][1].append(s.polygon)
        else:
            runs.append((s.kind, [s.polygon]))
    for kind, polys in runs:
        ax.add_collection(
            PolyCollection(
                polys, facecolors=SURFACE_COLOURS.get(kind, "#999999"), edgecolors="none", zorder=1
            )
        )
    for m_kind, style in MARKING_STYLES.items():
        lines = [m.points for m in town.markings if m.kind == m_kind]
        if lines:
            ax.add_collection(LineCollection(lines, zorder=2, **style))
    if town.ceilings:
        ax.add_collection(
            PolyCollection(
                [c.polygon for c in town.ceilings],
                facecolors="#303030",
                alpha=0.35,
                edgecolors="#202020",
                lw=0.4,
                zorder=4,
            )
        )
    for kind, colour in STRUCTURE_COLOURS.items():
        sts = [s for s in town.structures if s.kind == kind]
        if not sts:
            continue
        if kind == "building":
            hmax = max(s.height for s in sts)
            shade = [0.55 + 0.45 * (1 - s.height / hmax) for s in sts]
            base = np.array(matplotlib.colors.to_rgb(colour))
            faces = [tuple(base * f) for f in shade]
        else:
            faces = colour
        ax.add_collection(
            PolyCollection([s.polygon for s in sts], facecolors=faces, edgecolors="#3b3b3b", lw=0.2, zorder=3)
        )
    if routes:
        for k, (name, r) in enumerate(sorted(town.routes.items())):
            c = ROUTE_COLOURS[k % len(ROUTE_COLOURS)]
            ax.plot(r.path[:, 0], r.path[:, 1], color=c, lw=2.2, alpha=0.9, zorder=5, solid_capstyle="round")
            ax.plot(*r.goal, "o", color=c, ms=6, mec="black", mew=0.6, zorder=6)
            x, y, hd = r.start
            ax.annotate(
                "",
                xy=(x + 8 * np.cos(hd), y + 8 * np.sin(hd)),
                xytext=(x, y),
                zorder=6,
                arrowprops=dict(arrowstyle="-|>", color=c, lw=1.5),
            )
            # label beside the start, on the left of the start heading, staggered by route
            lx = x - (6 + 4 * (k % 2)) * np.sin(hd)
            ly = y + (6 + 4 * (k % 2)) * np.cos(hd)
            ax.text(
                lx,
                ly,
                name,
                color="black",
                fontsize=8,
                fontweight="bold",
                zorder=7,
                ha="center",
                va="center",
                bbox=dict(boxstyle="round,pad=0.15", fc=c, ec="black", lw=0.4, alpha=0.9),
            )
    ax.set_xlim(xmin - pad, xmax + pad)
    ax.set_ylim(ymin - pad, ymax + pad)  # y grows upwards: north up
    ax.set_aspect("equal")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    n_lanes = len(town.lane_ids)
    ax.set_title(
        f"{town.name}: {n_lanes} lanes ({len(town.junction_lanes)} in junctions), "
        f"{sum(s.kind == 'building' for s in town.structures)} buildings",
        fontsize=9,
    )
    fig.tight_layout()
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=dpi)
    return fig
