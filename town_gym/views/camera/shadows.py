"""Ground shadows of a town's structures for a sun direction, as a coverage mask the camera samples.

The ground is flat and the structures are vertical prisms, so the shadow of a prism from height
``b`` to ``h`` is its footprint swept along the ground by the sun's horizontal direction from
``b / tan(elevation)`` to ``h / tan(elevation)`` metres (away from the sun): the footprint at both
ends and one quadrilateral per footprint edge. The polygons are filled at half the mask's texel
size and averaged 2 x 2, so shadow edges are soft by half a texel. Built once per town and sun
direction (0.3-0.8 s of CPU for the four towns) and kept in a small per-process cache.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from PIL import Image, ImageDraw

SHADOW_RESOLUTION = 0.5  # m per mask texel
MIN_ELEVATION_DEG = 3.0  # a lower sun would cast shadows across the whole town
_CACHE: dict[tuple, ShadowMask] = {}
_CACHE_SIZE = 8


@dataclass(frozen=True)
class ShadowMask:
    """Shadow coverage over a town.

    Attributes:
        data: ``(rows, cols)`` uint8, 255 = full shadow; row 0 is the southern edge.
        x0: world x of the left edge of column 0, m.
        y0: world y of the bottom edge of row 0, m.
        resolution: texel size, m.
    """

    data: np.ndarray
    x0: float
    y0: float
    resolution: float


def _prisms(scene: Any) -> list[tuple[np.ndarray, float, float]]:
    """(footprint, bottom, top) of every prism of a ``renderer.SceneGeometry`` (decks included)."""
    return [
        (scene.verts[v0 : v0 + n], float(b), float(h))
        for v0, n, b, h in zip(scene.s_vstart, scene.s_vcount, scene.s_bottom, scene.s_height, strict=True)
    ]


def shadow_mask(town: Any, scene: Any, sun_azimuth_deg: float, sun_elevation_deg: float,
                resolution: float = SHADOW_RESOLUTION) -> ShadowMask:
    """The ground shadow mask of ``town`` under a sun at the given azimuth and elevation (degrees).

    Args:
        town: the town (reads ``name`` and ``bounds``).
        scene: its packed prisms (``town_gym.views.camera.renderer.SceneGeometry``).
        sun_azimuth_deg: sun direction, degrees CCW from east.
        sun_elevation_deg: sun elevation, degrees (clamped to at least ``MIN_ELEVATION_DEG``).
        resolution: mask texel size, m.
    """
    key = (town.name, id(town), round(sun_azimuth_deg, 3), round(sun_elevation_deg, 3), resolution)
    hit = _CACHE.get(key)
    if hit is not None:
        return hit
    az = math.radians(sun_azimuth_deg)
    el = math.radians(max(sun_elevation_deg, MIN_ELEVATION_DEG))
    per_m = -np.array([math.cos(az), math.sin(az)]) / math.tan(el)  # shadow offset per metre of height
    prisms = _prisms(scene)
    longest = max((h for _, _, h in prisms), default=0.0) * float(np.hypot(*per_m))
    xmin, ymin, xmax, ymax = (float(b) for b in town.bounds)
    margin = 40.0 + longest
    x0, y0 = xmin - margin, ymin - margin
    fine = resolution / 2.0
    cols = int(math.ceil((xmax - xmin + 2 * margin) / resolution))
    rows = int(math.ceil((ymax - ymin + 2 * margin) / resolution))
    img = Image.new("L", (2 * cols, 2 * rows), 0)
    draw = ImageDraw.Draw(img)

    def px(p: np.ndarray) -> list[tuple[float, float]]:
        q = (p - (x0, y0)) / fine
        return [(float(a), float(b)) for a, b in q]

    for poly, bottom, top in prisms:
        lo, hi = poly + bottom * per_m, poly + top * per_m
        draw.polygon(px(lo), fill=255)
        draw.polygon(px(hi), fill=255)
        for i in range(len(poly)):
            j = (i + 1) % len(poly)
            draw.polygon(px(np.array([lo[i], lo[j], hi[j], hi[i]])), fill=255)
    fine_mask = np.asarray(img, dtype=np.uint16)  # row 0 = y0 (south): PIL rows follow our y here
    data = (fine_mask.reshape(rows, 2, cols, 2).sum(axis=(1, 3)) // 4).astype(np.uint8)
    mask = ShadowMask(np.ascontiguousarray(data), x0, y0, resolution)
    if len(_CACHE) >= _CACHE_SIZE:
        _CACHE.pop(next(iter(_CACHE)))
    _CACHE[key] = mask
    return mask
