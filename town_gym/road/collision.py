"""Collision geometry: exact oriented-box overlap with polygons and boxes, and the structure index.

A **collision** (a termination mode of :mod:`town_gym.task.termination`): the ego box (the oriented
bounding box of :class:`town_gym.vehicle.dynamics.EgoState`) overlaps the footprint polygon of a solid
``Structure`` of the town (building, barrier, tunnel wall, pole, ...) or the box of another
vehicle. A collision *event* is an object the ego overlaps now and did not overlap at the previous
step; any event ends the episode. Exact oriented-box/polygon overlap (vertex containment both ways
and edge crossings).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

Point = tuple[float, float]


def point_in_polygon(px: float, py: float, poly: Sequence[Point]) -> bool:
    """Even-odd ray-casting test of a point against a simple polygon (any orientation)."""
    inside = False
    n = len(poly)
    x0, y0 = poly[n - 1]
    for i in range(n):
        x1, y1 = poly[i]
        if (y1 > py) != (y0 > py):
            xc = x0 + (py - y0) * (x1 - x0) / (y1 - y0)
            if px < xc:
                inside = not inside
        x0, y0 = x1, y1
    return inside


def _segments_cross(ax: float, ay: float, bx: float, by: float,
                    cx: float, cy: float, dx: float, dy: float) -> bool:
    """True when the closed segments AB and CD intersect (touching counts)."""
    d1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    d2 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
    d3 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
    d4 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
    if ((d1 > 0 and d2 < 0) or (d1 < 0 and d2 > 0)) and ((d3 > 0 and d4 < 0) or (d3 < 0 and d4 > 0)):
        return True

    def on_seg(px, py, qx, qy, rx, ry):  # r on segment pq, given collinear
        return min(px, qx) <= rx <= max(px, qx) and min(py, qy) <= ry <= max(py, qy)

    if d1 == 0 and on_seg(ax, ay, bx, by, cx, cy):
        return True
    if d2 == 0 and on_seg(ax, ay, bx, by, dx, dy):
        return True
    if d3 == 0 and on_seg(cx, cy, dx, dy, ax, ay):
        return True
    if d4 == 0 and on_seg(cx, cy, dx, dy, bx, by):
        return True
    return False


def _segment_hits_box(x0: float, y0: float, x1: float, y1: float, hl: float, hw: float) -> bool:
    """Whether a segment, in the box's frame, meets the closed box ``|x| <= hl, |y| <= hw``.

    Liang-Barsky clipping of the segment against the four slabs.
    """
    dx = x1 - x0
    dy = y1 - y0
    t0 = 0.0
    t1 = 1.0
    for p, q in ((-dx, x0 + hl), (dx, hl - x0), (-dy, y0 + hw), (dy, hw - y0)):
        if p == 0.0:
            if q < 0.0:
                return False
        else:
            r = q / p
            if p < 0.0:
                if r > t1:
                    return False
                if r > t0:
                    t0 = r
            else:
                if r < t0:
                    return False
                if r < t1:
                    t1 = r
    return True


def box_polygon_overlap(
    cx: float, cy: float, yaw: float, length: float, width: float,
    corners: Sequence[Point], poly: Sequence[Point],
) -> bool:
    """Exact overlap of an oriented box with a simple polygon (convex or not).

    Args:
        cx: box centre x, m.
        cy: box centre y, m.
        yaw: box heading, rad.
        length: box length, m.
        width: box width, m.
        corners: the box's four corners (as from ``EgoState.corners()``).
        poly: the polygon's vertices.

    Returns:
        True when the interiors or boundaries intersect.
    """
    c = math.cos(yaw)
    s = math.sin(yaw)
    hl = 0.5 * length
    hw = 0.5 * width
    for px, py in poly:
        dx = px - cx
        dy = py - cy
        if abs(dx * c + dy * s) <= hl and abs(-dx * s + dy * c) <= hw:
            return True
    for qx, qy in corners:
        if point_in_polygon(qx, qy, poly):
            return True
    n = len(poly)
    for i in range(4):
        ax, ay = corners[i]
        bx, by = corners[(i + 1) % 4]
        x0, y0 = poly[n - 1]
        for j in range(n):
            x1, y1 = poly[j]
            if _segments_cross(ax, ay, bx, by, x0, y0, x1, y1):
                return True
            x0, y0 = x1, y1
    return False


# Reference point of a grid cell, as a fraction of the cell: off-centre on purpose, so that it does
# not fall on the vertices and edges of geometry built on round coordinates.
_REF = (0.5 + 0.0731, 0.5 + 0.0419)


def _points_in_polygon(pts: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Vectorised even-odd test of many points against one polygon (init-time helper)."""
    x = pts[:, 0:1]
    y = pts[:, 1:2]
    x0 = poly[:, 0][None, :]
    y0 = poly[:, 1][None, :]
    x1 = np.roll(poly[:, 0], -1)[None, :]
    y1 = np.roll(poly[:, 1], -1)[None, :]
    straddle = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    return (straddle & (x < xc)).sum(axis=1) % 2 == 1


class StructureIndex:
    """Grid index over the edges of the town's solid structures, for exact box collision queries.

    Every polygon edge is stored in the grid cells its bounding box covers; each cell also knows,
    for every structure with edges in it, whether the cell's reference point lies inside it, and
    which structures contain the whole cell. A query for an oriented box then looks only at the
    cells under the box:

    1. an edge in those cells that crosses a side of the box, or has an end inside the box, is an
       overlap (this covers polygons smaller than the box);
    2. otherwise a structure overlaps the box only if it contains the box entirely; a box corner
       is inside a structure when its cell lies inside it, or when the segment from the cell's
       reference point to the corner crosses that structure's edges an odd number of times if
       the reference point is outside (even if inside); all those edges are in the cell. (The
       cells' reference points sit off-centre so that they never fall on the round-numbered
       vertices of built geometry.)

    The cost depends on the number of edges near the car, never on the size or number of the
    structures in the town. It agrees with :func:`box_polygon_overlap` (exact) on every polygon.

    Args:
        structures: the town's ``Structure`` objects (non-solid ones are skipped).
        cell: grid cell size, m.
    """

    def __init__(self, structures: Sequence, cell: float = 4.0) -> None:
        self.cell = float(cell)
        self.inv = 1.0 / self.cell
        self.kinds: list[str] = []
        self.polygons: list[np.ndarray] = []
        edges: dict[tuple[int, int], list] = {}
        centre_inside: dict[tuple[int, int], dict[int, bool]] = {}
        interior: dict[tuple[int, int], list[int]] = {}
        c = self.cell
        for st in structures:
            if not getattr(st, "solid", True):
                continue
            poly = np.asarray(st.polygon, dtype=np.float64)
            if poly.ndim != 2 or len(poly) < 3:
                continue
            k = len(self.polygons)
            self.polygons.append(poly)
            self.kinds.append(st.kind)
            mine: set[tuple[int, int]] = set()
            n = len(poly)
            for i in range(n):
                x0, y0 = float(poly[i, 0]), float(poly[i, 1])
                x1, y1 = float(poly[(i + 1) % n, 0]), float(poly[(i + 1) % n, 1])
                # unit normal and offset of the edge's line, for a cheap distance rejection
                el = math.hypot(x1 - x0, y1 - y0)
                nx, ny = ((y0 - y1) / el, (x1 - x0) / el) if el > 0.0 else (0.0, 0.0)
                nd = nx * x0 + ny * y0
                for ix in range(math.floor(min(x0, x1) / c), math.floor(max(x0, x1) / c) + 1):
                    for iy in range(math.floor(min(y0, y1) / c), math.floor(max(y0, y1) / c) + 1):
                        edges.setdefault((ix, iy), []).append((x0, y0, x1, y1, k, nx, ny, nd))
                        mine.add((ix, iy))
            cells = sorted(mine)
            centres = (np.array(cells, dtype=np.float64) + _REF) * c
            for cell_key, inside in zip(cells, _points_in_polygon(centres, poly), strict=True):
                centre_inside.setdefault(cell_key, {})[k] = bool(inside)
            # cells without edges inside the polygon's bounding box: wholly inside or outside
            gx0, gy0 = math.floor(poly[:, 0].min() / c), math.floor(poly[:, 1].min() / c)
            gx1, gy1 = math.floor(poly[:, 0].max() / c), math.floor(poly[:, 1].max() / c)
            rest = [(ix, iy) for ix in range(gx0, gx1 + 1) for iy in range(gy0, gy1 + 1)
                    if (ix, iy) not in mine]
            if rest:
                centres = (np.array(rest, dtype=np.float64) + 0.5) * c
                for cell_key, inside in zip(rest, _points_in_polygon(centres, poly), strict=True):
                    if inside:
                        interior.setdefault(cell_key, []).append(k)
        self._edges = {key: tuple(v) for key, v in edges.items()}
        self._centre_inside = centre_inside
        self._interior = {key: tuple(v) for key, v in interior.items()}

    def __len__(self) -> int:
        return len(self.polygons)

    def __bool__(self) -> bool:
        return bool(self.polygons)

    def overlapping(self, cx: float, cy: float, yaw: float, length: float, width: float,
                    corners: Sequence[Point]) -> list[int]:
        """Indices of the structures the oriented box overlaps, sorted.

        Args:
            cx: box centre x, m.
            cy: box centre y, m.
            yaw: box heading, rad.
            length: box length, m.
            width: box width, m.
            corners: the box's four corners in order around the box (``EgoState.corners()``).
        """
        inv = self.inv
        (ax, ay), (bx, by), (qx, qy), (dx, dy) = corners
        xmin = min(ax, bx, qx, dx)
        xmax = max(ax, bx, qx, dx)
        ymin = min(ay, by, qy, dy)
        ymax = max(ay, by, qy, dy)
        ix0, ix1 = math.floor(xmin * inv), math.floor(xmax * inv)
        iy0, iy1 = math.floor(ymin * inv), math.floor(ymax * inv)
        edges_get = self._edges.get
        found: set[int] | None = None
        near = None
        for ix in range(ix0, ix1 + 1):
            for iy in range(iy0, iy1 + 1):
                cell = edges_get((ix, iy))
                if cell is None:
                    continue
                if near is None:
                    near = []
                near.append(cell)
        if near is None and not self._interior:
            return []
        c = math.cos(yaw)
        s = math.sin(yaw)
        hl = 0.5 * length
        hw = 0.5 * width
        reach = math.hypot(hl, hw) + 1e-9
        if near is not None:
            for cell in near:
                for x0, y0, x1, y1, k, nx, ny, nd in cell:
                    if found is not None and k in found:
                        continue
                    if abs(nx * cx + ny * cy - nd) > reach:  # the edge's line misses the box's circle
                        continue
                    if (max(x0, x1) < xmin or min(x0, x1) > xmax or max(y0, y1) < ymin
                            or min(y0, y1) > ymax):
                        continue
                    ex = x0 - cx
                    ey = y0 - cy
                    fx = x1 - cx
                    fy = y1 - cy
                    if _segment_hits_box(ex * c + ey * s, -ex * s + ey * c, fx * c + fy * s, -fx * s + fy * c,
                                         hl, hw):
                        if found is None:
                            found = set()
                        found.add(k)
        # containment of the whole box: test one corner (no edge crosses the box here)
        cell_key = (math.floor(ax * inv), math.floor(ay * inv))
        for k in self._interior.get(cell_key, ()):
            if found is None:
                found = set()
            found.add(k)
        inside = self._centre_inside.get(cell_key)
        if inside:
            mx = (cell_key[0] + _REF[0]) * self.cell
            my = (cell_key[1] + _REF[1]) * self.cell
            crossings: dict[int, int] = {}
            sx0, sx1 = (mx, ax) if mx < ax else (ax, mx)
            sy0, sy1 = (my, ay) if my < ay else (ay, my)
            for x0, y0, x1, y1, k, _, _, _ in self._edges[cell_key]:
                if (max(x0, x1) < sx0 or min(x0, x1) > sx1 or max(y0, y1) < sy0 or min(y0, y1) > sy1):
                    continue
                if _segments_cross(mx, my, ax, ay, x0, y0, x1, y1):
                    crossings[k] = crossings.get(k, 0) + 1
            for k, centre_in in inside.items():
                if centre_in != (crossings.get(k, 0) % 2 == 1):
                    if found is None:
                        found = set()
                    found.add(k)
        return sorted(found) if found else []


def boxes_overlap(a, b) -> bool:
    """Exact overlap of two oriented boxes given as ``EgoState``-like objects."""
    return box_polygon_overlap(a.x, a.y, a.yaw, a.length, a.width, a.corners(), b.corners())


def box_corners(x: float, y: float, yaw: float, length: float, width: float) -> tuple[Point, ...]:
    """Corners of an oriented box, m: front-left, front-right, rear-right, rear-left.

    Args:
        x: centre x, m.
        y: centre y, m.
        yaw: heading, rad.
        length: length along the heading, m.
        width: width, m.
    """
    c = math.cos(yaw)
    s = math.sin(yaw)
    ax, ay = 0.5 * length * c, 0.5 * length * s
    bx, by = -0.5 * width * s, 0.5 * width * c
    return ((x + ax + bx, y + ay + by), (x + ax - bx, y + ay - by),
            (x - ax - bx, y - ay - by), (x - ax + bx, y - ay + by))
