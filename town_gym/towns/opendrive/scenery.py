"""Scenery the OpenDRIVE files lack, generated from the road layout: buildings and street-light poles.

**Buildings.** Every lane of the town (drivable lanes, sidewalks, shoulders, curbs, medians,
parking, lanes of type ``none``, at any height: a deck counts over the ground below it) is
rasterised on a 1 m grid and grown by the town's ``setback`` (metres from the outer edge of the
sidewalk or shoulder to a facade); the grid's free cells within ``depth`` metres of a lane (blocks
between roads and a band along the outer roads, not the empty fields beyond) get rectangular
buildings by the same quadtree lot split as the built-in towns
(:func:`town_gym.towns.layouts.builder.place_buildings`), with the lot sizes, heights and density of the
town's :class:`SceneryStyle` (:data:`STYLES`).

**Poles.** A street-light pole (0.3 m square, ``pole_height`` metres) every ``pole_spacing``
metres along the middle of every sidewalk lane outside junctions, kept only where it stands
clear of every drivable lane.

Both are seeded from the town's name (:func:`scenery_seed`): the same town always gets the same
scenery. Poles and buildings are solid: touching one is a collision, as in the built-in towns.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np

from town_gym.road.town import Structure
from town_gym.towns.layouts.builder import place_buildings
from town_gym.towns.layouts.geometry import dilate, rasterize
from town_gym.towns.opendrive.network import TOWN_LANE_TYPES, OpenDriveNetwork

GRID = 1.0  # m per occupancy cell
POLE_HALF = 0.15  # m: half the side of a pole's square footprint
POLE_CLEARANCE = 0.5  # m a pole keeps from any drivable lane


@dataclass(frozen=True)
class SceneryStyle:
    """A town's building style (all lengths in metres).

    Attributes:
        heights: building heights drawn uniformly from this range.
        max_size: side of the largest lot before splitting.
        min_size: smallest lot side kept.
        density: share of free lots that get a building (the rest stay open ground).
        setback: free ground between any road surface and a facade.
        depth: how far from the nearest surface buildings may stand.
        pole_spacing: distance between street-light poles along a sidewalk (0: none).
        pole_height: pole height.
    """

    heights: tuple[float, float]
    max_size: float = 30.0
    min_size: float = 8.0
    density: float = 1.0
    setback: float = 2.0
    depth: float = 40.0
    pole_spacing: float = 30.0
    pole_height: float = 7.0


STYLES: dict[str, SceneryStyle] = {
    # small European town of low houses and shops
    "Town01": SceneryStyle(heights=(5.0, 14.0), max_size=24.0, density=0.9, depth=30.0),
    "Town02": SceneryStyle(heights=(5.0, 14.0), max_size=20.0, density=0.9, depth=30.0),
    # downtown: tall blocks, built to the edge of the deep blocks
    "Town03": SceneryStyle(heights=(10.0, 60.0), max_size=34.0, depth=60.0),
    # a small town by a highway loop in the mountains: mid-rise, sparse away from the town
    "Town04": SceneryStyle(heights=(6.0, 30.0), max_size=30.0, density=0.6, setback=4.0, depth=35.0),
    # grid city with a raised highway: mid- to high-rise
    "Town05": SceneryStyle(heights=(8.0, 45.0), max_size=30.0, depth=50.0),
    # Michigan-style suburban boulevards and long highways: low, sparse, far back
    "Town06": SceneryStyle(
        heights=(6.0, 30.0), max_size=30.0, density=0.5, setback=8.0, depth=40.0, pole_spacing=40.0
    ),
    # rural village and farmland: a few low barns and houses
    "Town07": SceneryStyle(
        heights=(4.0, 9.0), max_size=18.0, density=0.35, setback=4.0, depth=25.0, pole_spacing=0.0
    ),
}
"""The scenery style of each real town (by CARLA name), after the look of CARLA's own towns."""


def scenery_seed(name: str) -> int:
    """The seed of a town's scenery: a CRC-32 of its name (stable across runs and machines)."""
    return zlib.crc32(name.encode())


def generate_scenery(network: OpenDriveNetwork, style: SceneryStyle, seed: int) -> list[Structure]:
    """Buildings and poles for a converted town (see the module docstring).

    Args:
        network: the converted network (every lane of every type, lane type ``none`` included,
            is kept free).
        style: the town's style.
        seed: the generator's seed.

    Returns:
        The structures, buildings first.
    """
    rng = np.random.default_rng(seed)
    polys = [np.concatenate([nl.left, nl.right[::-1]]) for nl in network.lanes.values()]
    allp = np.concatenate(polys)
    pad = style.depth + style.max_size
    x0, y0 = float(allp[:, 0].min()) - pad, float(allp[:, 1].min()) - pad
    x1, y1 = float(allp[:, 0].max()) + pad, float(allp[:, 1].max()) + pad
    nx, ny = int(math.ceil((x1 - x0) / GRID)), int(math.ceil((y1 - y0) / GRID))
    taken = np.zeros((ny, nx), dtype=bool)
    for poly in polys:
        rasterize(poly, taken, x0, y0, GRID)
    near = dilate(taken, int(math.ceil(style.depth / GRID)))
    occ = dilate(taken, int(math.ceil(style.setback / GRID))) | ~near
    out = place_buildings(
        occ,
        (x0, y0, x1, y1),
        rng,
        res=GRID,
        max_size=style.max_size,
        min_size=style.min_size,
        heights=style.heights,
        density=style.density,
    )
    if style.pole_spacing > 0:
        out += _poles(network, style, x0, y0, nx, ny)
    return out


def _poles(network: OpenDriveNetwork, style: SceneryStyle, x0: float, y0: float, nx: int, ny: int) -> list:
    drivable = np.zeros((ny, nx), dtype=bool)
    for nl in network.lanes.values():
        if nl.type in TOWN_LANE_TYPES:
            rasterize(np.concatenate([nl.left, nl.right[::-1]]), drivable, x0, y0, GRID)
    drivable = dilate(drivable, int(math.ceil((POLE_CLEARANCE + POLE_HALF) / GRID)))
    out = []
    for key in sorted(network.lanes, key=lambda k: (k[0], k[1], k[2])):
        nl = network.lanes[key]
        if nl.type != "sidewalk" or nl.junction != "-1":
            continue
        mid = 0.5 * (nl.left + nl.right)
        seg = np.hypot(*np.diff(mid, axis=0).T)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        if s[-1] < 0.5 * style.pole_spacing:
            continue
        for d in np.arange(0.5 * style.pole_spacing, s[-1], style.pole_spacing):
            px, py = float(np.interp(d, s, mid[:, 0])), float(np.interp(d, s, mid[:, 1]))
            i, j = int((px - x0) / GRID), int((py - y0) / GRID)
            if not (0 <= i < nx and 0 <= j < ny) or drivable[j, i]:
                continue
            sq = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float) * POLE_HALF + (px, py)
            out.append(Structure("pole", sq, style.pole_height))
    return out


__all__ = ["STYLES", "SceneryStyle", "generate_scenery", "scenery_seed"]
