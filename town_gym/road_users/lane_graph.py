"""The lanes the road users live on: the lane graph traffic and walkers read, and the road-user record.

- :class:`RoadUser`: a box on the road other than the ego (a vehicle or a walker), what the env,
  the renderers, the collisions and the route follower read.
- :class:`TownRoads`: what the road users need of a town, computed once per town: the lane graph
  (successors, predecessors, parallel lanes) as :class:`LaneRec` records, the junction lanes'
  conflict sets, the levels of crossing lanes (overpasses), the junction cells and a spawn grid.
- :func:`lane_pose`: the pose at ``(s, lat)`` on a lane without highway-env's generic calls.
- :class:`SampleGrid`: points bucketed in cells, for the spawn searches around the ego.
- The occupancy table both read: lane record -> list of ``(rear s, front s, speed along the
  lane, id)`` of everything on that lane (id -1: the ego, -2: a crossing walker), built by
  :class:`town_gym.road_users.traffic.Traffic` every step and handed to the walkers.

``docs/traffic.md`` describes the conflict sets and the levels.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
from highway_env.road.lane import CircularLane, StraightLane

from town_gym.road.collision import box_corners
from town_gym.road.lane_index import _centreline_and_half_widths

if TYPE_CHECKING:  # pragma: no cover
    from town_gym.road.town import LaneId, Town

CURVE_ACCEL = 2.5
"""Lateral acceleration a vehicle allows itself in curves, m/s^2."""
CONFLICT_PARALLEL = 3.0
"""Junction lanes closer than this (centre to centre, running side by side) conflict, m."""
CONFLICT_CROSSING = 5.2
"""Junction lanes closer than this at an angle above 20 deg conflict, m (a car's diagonal)."""
FORK_SKIP = 8.0
"""Two lanes forking from one lane are compared only beyond this arc length, m."""
SAMPLE_STEP = 2.0
"""Spacing of the lane samples the spawn search draws from, m."""
GRID_CELL = 40.0
"""Cell of the spawn grid, m."""
JUNCTION_CELL = 4.0
"""Cell of the map of where junction lanes lie, m: the ego's front is looked up on the lanes only in
the cells it marks (elsewhere no junction lane can contain it)."""
LEVEL_ANGLE = math.radians(30.0)
"""Ordinary lanes crossing at more than this angle are on different levels (an overpass)."""
Occupancy = Mapping["LaneRec", list]
"""Lane record -> ``[(rear s, front s, speed along the lane, id), ...]`` of everything on the lane, m
and m/s (id -1: the ego, -2: a crossing walker's obstacle)."""


class RoadUser:
    """A box on the road other than the ego: what the env, the renderers and the collisions read.

    Attributes:
        id: unique within the episode.
        kind: ``"vehicle"`` or ``"pedestrian"``.
        x: centre x, m.
        y: centre y, m.
        yaw: heading, rad.
        speed: speed along the heading, m/s.
        length: box length, m.
        width: box width, m.
        height: box height, m (the camera draws it).
        color: ``0xRRGGBB`` or -1 (the style's vehicle colour).
        lane: the lane the centre is on, for the level test (``None``: on no lane).
    """

    __slots__ = ("id", "kind", "x", "y", "yaw", "speed", "length", "width", "height", "color", "lane")

    def __init__(self, uid: int, kind: str, length: float, width: float, height: float, color: int) -> None:
        self.id = uid
        self.kind = kind
        self.x = self.y = self.yaw = self.speed = 0.0
        self.length = length
        self.width = width
        self.height = height
        self.color = color
        self.lane = None

    def corners(self) -> tuple[tuple[float, float], ...]:
        """The box's corners, m: front-left, front-right, rear-right, rear-left."""
        return box_corners(self.x, self.y, self.yaw, self.length, self.width)


class LaneRec:
    """A lane as the per-vehicle step reads it.

    Attributes, because a look-up by lane id (a tuple, hashed at every look-up) cost more than the
    arithmetic of the step. Traffic keeps a vehicle's lane, plan and occupancy table in records.

    Attributes:
        id: the lane id.
        length: m.
        junction: whether it is a junction lane.
        vmax: the curve's speed cap ``sqrt(CURVE_ACCEL * radius)``, m/s (inf on a straight).
        geom: its geometry for :func:`lane_pose`.
        succ: the successors' records.
        side: the records of the parallel lanes ``(left, right)`` (None where none), or None.
    """

    __slots__ = ("id", "length", "junction", "vmax", "geom", "succ", "side")

    def __init__(self, lid: LaneId, length: float, junction: bool, vmax: float, geom: tuple) -> None:
        self.id = lid
        self.length = length
        self.junction = junction
        self.vmax = vmax
        self.geom = geom
        self.succ: tuple = ()
        self.side: tuple | None = None


# ---- lane geometry without highway-env's generic calls (they dominate the step otherwise) ----
def _lane_geometry(lane) -> tuple:
    if isinstance(lane, StraightLane):  # the heading is a constant of the lane: computed once
        ux, uy = float(lane.direction[0]), float(lane.direction[1])
        return (0, float(lane.start[0]), float(lane.start[1]), ux, uy, math.atan2(uy, ux))
    if isinstance(lane, CircularLane):
        return (1, float(lane.center[0]), float(lane.center[1]), float(lane.radius),
                float(lane.start_phase), float(lane.direction))
    return (2, lane)


def lane_pose(geom: tuple, s: float, lat: float) -> tuple[float, float, float]:
    """Position (m) and heading (rad) at ``(s, lat)`` on a lane (highway-env's position and heading_at)."""
    if geom[0] == 0:
        _, x0, y0, ux, uy, h = geom
        return x0 + s * ux - lat * uy, y0 + s * uy + lat * ux, h
    if geom[0] == 1:
        _, cx, cy, r, phi0, d = geom
        phi = d * s / r + phi0
        rr = r - lat * d
        return cx + rr * math.cos(phi), cy + rr * math.sin(phi), phi + 0.5 * math.pi * d
    lane = geom[1]
    p = lane.position(s, lat)
    return float(p[0]), float(p[1]), float(lane.heading_at(s))


class SampleGrid:
    """Points ``(x, y, item, s)`` bucketed in ``GRID_CELL`` cells, for searches around the ego.

    Args:
        rows: the points (x and y in m, an item number, an arc length in m).
    """

    def __init__(self, rows: Sequence[tuple[float, float, float, float]]) -> None:
        a = np.array(rows, dtype=np.float64).reshape(-1, 4)
        key = np.floor(a[:, :2] / GRID_CELL).astype(np.int64)
        order = np.lexsort((key[:, 1], key[:, 0]))
        self.samples = a[order]
        key = key[order]
        self.cells: dict = {}
        self._block: dict = {}
        if len(a):
            change = np.nonzero(np.any(np.diff(key, axis=0) != 0, axis=1))[0] + 1
            starts = np.concatenate([[0], change])
            ends = np.concatenate([change, [len(a)]])
            for b, e in zip(starts, ends, strict=True):
                self.cells[(int(key[b, 0]), int(key[b, 1]))] = (int(b), int(e))

    def near(self, x: float, y: float, radius: float) -> np.ndarray:
        """The points within ``radius`` m of ``(x, y)``, ``(n, 4)``."""
        block, d2 = self.block_d2(x, y, radius)
        return block[d2 <= radius * radius]

    def block_d2(self, x: float, y: float, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """The points :meth:`near` filters (those of the cells around ``(x, y)``) and their distances.

        Returns:
            The points, ``(n, 4)``, in :meth:`near`'s order, and their squared distances to
            ``(x, y)``, m^2. Callers that only count or sample the points within ``radius`` skip
            copying them (the copy cost more than the rest).
        """
        r = int(math.ceil(radius / GRID_CELL))
        cx, cy = int(math.floor(x / GRID_CELL)), int(math.floor(y / GRID_CELL))
        hit = self._block.get((cx, cy, r))
        if hit is None:  # the points of the cells around this one, gathered once per cell
            parts = [self.samples[b:e] for ix in range(cx - r, cx + r + 1) for iy in range(cy - r, cy + r + 1)
                     if (cell := self.cells.get((ix, iy))) is not None for b, e in (cell,)]
            block = np.concatenate(parts) if parts else np.zeros((0, 4))
            hit = self._block[(cx, cy, r)] = (block, np.ascontiguousarray(block[:, 0]),
                                               np.ascontiguousarray(block[:, 1]))
        block, xs, ys = hit
        return block, (xs - x) ** 2 + (ys - y) ** 2


def cell_key(ix: int, iy: int) -> int:
    """One integer for a grid cell (unique while ``|iy| < 2**19``, 2,000 km of 4 m cells)."""
    return (ix << 20) + iy


class TownRoads:
    """What traffic needs of a town, computed once per town: lane graph, conflicts, levels, spawn grid.

    Args:
        town: the town.
    """

    def __init__(self, town: Town) -> None:
        self.town = town
        ids = town.lane_ids
        self.geom = {lid: _lane_geometry(town.lane(lid)) for lid in ids}
        self.length = {lid: float(town.lane(lid).length) for lid in ids}
        # every lane id below is the one object of ``town.lane_ids``: a look-up then compares by identity
        canon = {lid: lid for lid in ids}
        self.junction = frozenset(canon.get(lid, lid) for lid in town.junction_lanes)
        self.succ = {lid: tuple(canon[n] for n in town.successors(lid)) for lid in ids}
        pred: dict = defaultdict(list)
        for lid, nxt in self.succ.items():
            for n in nxt:
                pred[n].append(lid)
        self.pred = {lid: tuple(pred.get(lid, ())) for lid in ids}
        # parallel lanes of one road piece: index grows to the right of the direction of travel
        self.side: dict = {}
        for a, b, i in ids:
            if (a, b, i) in self.junction:
                continue
            left = canon.get((a, b, i - 1))
            right = canon.get((a, b, i + 1))
            if left or right:
                self.side[(a, b, i)] = (left, right)
        self.vmax = {}
        for lid in ids:
            g = self.geom[lid]
            self.vmax[lid] = math.sqrt(CURVE_ACCEL * g[3]) if g[0] == 1 else math.inf
        self.rec = {lid: LaneRec(lid, self.length[lid], lid in self.junction, self.vmax[lid], self.geom[lid])
                    for lid in ids}
        for lid, r in self.rec.items():
            r.succ = tuple(self.rec[n] for n in self.succ[lid])
            sides = self.side.get(lid)
            if sides is not None:
                r.side = tuple(None if n is None else self.rec[n] for n in sides)
        cl = dict(zip(ids, town.lane_index.centrelines, strict=True))
        self.conflicts = self._conflicts(cl)
        self._zones: dict = {}
        self.other_level = self._levels(cl)
        self._reach: dict = {}
        self._grid(cl)
        self.junction_cells = self._junction_cells()

    def _junction_cells(self) -> frozenset:
        """Keys (:func:`cell_key`) of the :data:`JUNCTION_CELL` cells a junction lane's surface may touch.

        A superset: every cell within the half width plus 1 m of a junction lane's centre line
        (the lane index's own polyline and half widths), found from points at most 0.5 m apart.
        Integer keys, not ``(ix, iy)`` tuples: thousands of tuples kept for good would make every
        full garbage collection of the process slower.
        """
        cells = set()
        for lid in self.junction:
            pts, half = _centreline_and_half_widths(self.town.lane(lid))
            for (x0, y0), (x1, y1), h in zip(pts[:-1], pts[1:], half, strict=True):
                reach = float(h) + 1.0 + 0.25  # + half the spacing of the points
                n = int(math.ceil(math.hypot(x1 - x0, y1 - y0) / 0.5))
                for k in range(n + 1):
                    f = k / max(n, 1)
                    x, y = x0 + f * (x1 - x0), y0 + f * (y1 - y0)
                    c = JUNCTION_CELL
                    ix0, ix1 = math.floor((x - reach) / c), math.floor((x + reach) / c)
                    iy0, iy1 = math.floor((y - reach) / c), math.floor((y + reach) / c)
                    cells.update(cell_key(i, j) for i in range(ix0, ix1 + 1) for j in range(iy0, iy1 + 1))
        return frozenset(cells)

    def _conflicts(self, cl: dict) -> dict:
        """Junction lane ``a`` -> ``{b: end of the conflict zone on b, m}`` for the lanes ``b`` in conflict.

        The zone on ``b`` is the stretch of ``b`` close to ``a``; a vehicle on ``b`` whose rear has
        passed its end no longer stands in the way of ``a``.
        """
        jl = sorted(self.junction)
        pts, head, arc, box = {}, {}, {}, {}
        for lid in jl:
            p = np.asarray(cl[lid], dtype=np.float64)
            d = np.diff(p, axis=0)
            seg = np.hypot(d[:, 0], d[:, 1])
            h = np.arctan2(d[:, 1], d[:, 0])
            pts[lid] = p
            head[lid] = np.concatenate([h, h[-1:]])
            arc[lid] = np.concatenate([[0.0], np.cumsum(seg)]) * (self.length[lid] / max(seg.sum(), 1e-9))
            box[lid] = (p[:, 0].min(), p[:, 1].min(), p[:, 0].max(), p[:, 1].max())
        out: dict = {lid: {} for lid in jl}
        for i, a in enumerate(jl):
            ba = box[a]
            for b in jl[i + 1:]:
                bb = box[b]
                m = CONFLICT_CROSSING
                if ba[0] - m > bb[2] or bb[0] - m > ba[2] or ba[1] - m > bb[3] or bb[1] - m > ba[3]:
                    continue
                if b in self.succ[a] or a in self.succ[b]:
                    continue  # one follows the other: the car ahead is a leader, not a conflict
                ka = np.ones(len(pts[a]), dtype=bool)
                kb = np.ones(len(pts[b]), dtype=bool)
                if set(self.pred[a]) & set(self.pred[b]):  # a fork: close at its start by construction
                    ka = arc[a] > FORK_SKIP
                    kb = arc[b] > FORK_SKIP
                if not ka.any() or not kb.any():
                    continue
                pa, pb = pts[a][ka], pts[b][kb]
                dist = np.hypot(pa[:, None, 0] - pb[None, :, 0], pa[:, None, 1] - pb[None, :, 1])
                ang = np.abs(np.sin(head[a][ka][:, None] - head[b][kb][None, :]))
                close = (dist < CONFLICT_PARALLEL) | ((dist < CONFLICT_CROSSING) & (ang > 0.342))
                if close.any():
                    out[a][b] = float(arc[b][kb][close.any(axis=0)].max())
                    out[b][a] = float(arc[a][ka][close.any(axis=1)].max())
        return out

    def _levels(self, cl: dict) -> dict:
        """Ordinary lane -> frozenset of the ordinary lanes crossing it at an angle (another level)."""
        ids = [lid for lid in cl if lid not in self.junction]
        segs = []
        for k, lid in enumerate(ids):
            p = np.asarray(cl[lid], dtype=np.float64)
            for j in range(len(p) - 1):
                segs.append((k, p[j, 0], p[j, 1], p[j + 1, 0], p[j + 1, 1]))
        s = np.array(segs)
        out: dict = defaultdict(set)
        cell = 20.0
        buckets: dict = defaultdict(list)
        for n, (_, x0, y0, x1, y1) in enumerate(s):
            for ix in range(int(math.floor(min(x0, x1) / cell)), int(math.floor(max(x0, x1) / cell)) + 1):
                for iy in range(int(math.floor(min(y0, y1) / cell)), int(math.floor(max(y0, y1) / cell)) + 1):
                    buckets[(ix, iy)].append(n)
        for members in buckets.values():
            if len(members) < 2:
                continue
            m = s[members]
            k = m[:, 0].astype(int)
            ax, ay, bx, by = m[:, 1], m[:, 2], m[:, 3], m[:, 4]
            ux, uy = bx - ax, by - ay
            # proper crossing of every pair of segments in the cell
            d1 = ux[:, None] * (ay[None, :] - ay[:, None]) - uy[:, None] * (ax[None, :] - ax[:, None])
            d2 = ux[:, None] * (by[None, :] - ay[:, None]) - uy[:, None] * (bx[None, :] - ax[:, None])
            side = d1 * d2  # [i, j] < 0: the ends of j lie on both sides of i's line
            cross = (side < 0) & (side.T < 0)
            nrm = np.hypot(ux, uy)
            sin = np.abs(ux[:, None] * uy[None, :] - uy[:, None] * ux[None, :])
            sin /= nrm[:, None] * nrm[None, :]
            hit = cross & (sin > math.sin(LEVEL_ANGLE)) & (k[:, None] != k[None, :])
            for i, j in zip(*np.nonzero(hit), strict=True):
                out[ids[k[i]]].add(ids[k[j]])
        return {lid: frozenset(v) for lid, v in out.items()}

    def _grid(self, cl: dict) -> None:
        """Samples of the ordinary lanes every ``SAMPLE_STEP`` m, for the spawn search."""
        rows = []
        self.spawn_lanes = [lid for lid in cl if lid not in self.junction]
        for k, lid in enumerate(self.spawn_lanes):
            for j in range(int(self.length[lid] // SAMPLE_STEP)):
                s = (j + 0.5) * SAMPLE_STEP
                x, y, _ = lane_pose(self.geom[lid], s, 0.0)
                rows.append((x, y, k, s))
        self.grid = SampleGrid(rows)

    def zone_ends(self, lanes: tuple) -> tuple:
        """``((lane record, end of its conflict zone, m), ...)`` of the lanes in conflict with ``lanes``.

        ``lanes`` are records (a request). A lane in conflict with several of them has the farthest
        end: a vehicle on it stands in the way of the request while its rear is short of any of
        their zones. Cached per request.
        """
        hit = self._zones.get(lanes)
        if hit is None:
            ends: dict = {}
            for r in lanes:
                for c, end in self.conflicts.get(r.id, {}).items():
                    c = self.rec[c]
                    if c not in ends or end > ends[c]:
                        ends[c] = end
            hit = self._zones[lanes] = tuple(ends.items())
        return hit

    def reachable(self, lid: LaneId) -> frozenset:
        """Junction lanes reachable from ``lid`` without leaving the junction (``lid`` included if one)."""
        hit = self._reach.get(lid)
        if hit is None:
            seen = set()
            todo = [lid] if lid in self.junction else [n for n in self.succ[lid] if n in self.junction]
            while todo:
                q = todo.pop()
                if q in seen:
                    continue
                seen.add(q)
                todo.extend(n for n in self.succ[q] if n in self.junction)
            hit = self._reach[lid] = frozenset(seen)
        return hit
