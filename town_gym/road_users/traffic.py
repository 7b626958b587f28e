"""Other vehicles on the town's lanes: IDM speed, MOBIL lane changes, first-come-first-served junctions.

Traffic is off by default (``traffic_density=0``): the paper's runs are ego-only, and an env
without traffic never builds a :class:`Traffic` nor draws from its random stream. With
``traffic_density > 0`` (vehicles per km of lane) the env keeps about that many vehicles on the
lanes within :data:`SPAWN_RADIUS` of the ego, spawning new ones out of the ego's near field and
removing those that fall behind. ``docs/traffic.md`` is the manual; in short:

- **Lane following.** A vehicle lives on the lane graph: a lane, an arc length ``s`` on it, a
  lateral offset (non-zero only during a lane change) and a planned sequence of next lanes, each
  picked uniformly among the successors of the last (a dead end: the vehicle leaves the town).
  Its pose is the lane's at ``(s, lat)``. highway-env's ``ControlledVehicle`` instead steers a
  kinematic bicycle onto the lane with a proportional controller; we replace that by the exact
  lane pose because on 8 m-radius junction arcs the controller cuts corners by up to a metre, and
  a vehicle that is always on its lane is what makes the junction rule below exact and cheap.
- **Speed: IDM** with highway-env's constants (``IDMVehicle``: comfortable acceleration 3 m/s^2,
  comfortable deceleration 5 m/s^2, time gap 1.5 s, exponent 4), on bumper-to-bumper gaps to the
  leader along the planned path. The desired speed is the vehicle's own (:data:`DESIRED_SPEED`
  +- 20 %) capped by the curves ahead (``sqrt(a_lat / kappa)`` with :data:`CURVE_ACCEL`, reached
  with :data:`CURVE_DECEL`). Two changes: the jam distance is :data:`JAM_GAP` (2 m between
  bumpers; highway-env's 10 m is centre to centre with its 5 m cars, a highway value), and the
  deceleration is limited to :data:`MAX_DECEL` (what the tyres give; highway-env clips at 6 m/s^2
  both ways). A vehicle never moves its front past the rear of another vehicle ahead on its path
  (a hard limit under IDM, which only matters after a spawn or a cut-in); the ego is exempt:
  a car that cuts in front of traffic may be hit.
- **Lane changes: MOBIL** (highway-env's ``IDMVehicle.mobil`` with its thresholds: politeness 0,
  at least 0.2 m/s^2 of gain, at most 2 m/s^2 of braking imposed on the new follower, one
  decision per second), only between parallel lanes of one road piece (``(a, b, i)`` and
  ``(a, b, i +- 1)``), outside junctions, and not within :data:`LANE_CHANGE_END` of a lane's end.
  The vehicle then moves sideways at :data:`LANE_CHANGE_RATE`; until it has left its old lane it
  counts as a leader on both.
- **Junctions: first come, first served.** Every junction lane (connectors, roundabout rings:
  ``Town.junction_lanes``) has a conflict set: the other junction lanes whose centre lines pass
  within a vehicle's reach of it (``CONFLICT_PARALLEL`` m when running side by side,
  ``CONFLICT_CROSSING`` m at an angle), except lanes that follow one another and the first metres
  of lanes that fork from one lane. A vehicle that approaches a junction asks for its whole
  passage (the junction lanes of its plan up to the next ordinary lane) and waits at the line
  until it is granted. Requests are served in order of arrival (ties: lower id): a request is
  granted when none of its lanes conflicts with a lane that is occupied, held by a granted
  passage, or asked for by an earlier request; lanes are released as the rear passes their end.
  The ego takes part: on a junction lane it occupies the junction lanes under its centre and
  front and asks for every junction lane it can reach from there; approaching a junction it asks
  for every passage out of its lane, so traffic yields to an ego that came first; an ego that
  signals its turn (:meth:`Traffic.signal`, as the route follower does) asks only for the
  junction lanes it signalled. :attr:`Traffic.ego_granted` tells whether its turn has come.
- **Levels.** Lanes outside junctions that cross each other at an angle are at different levels
  (an overpass: at-grade crossings are junctions): vehicles on them neither interact nor collide
  (:meth:`Traffic.interacts`).

Cost: every step touches the vehicles near the ego and the lanes of their plans only; the spawn
search looks at the lane samples of the grid cells within :data:`SPAWN_RADIUS` every
:data:`SPAWN_EVERY` steps. Nothing scans the whole town after the first episode in it.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from highway_env.road.lane import CircularLane, StraightLane
from highway_env.vehicle.behavior import IDMVehicle

from town_gym.road.collision import box_corners
from town_gym.road.lane_index import _centreline_and_half_widths

if TYPE_CHECKING:  # pragma: no cover
    from town_gym.road.town import LaneId, Town
    from town_gym.road_users.pedestrians import Crowd
    from town_gym.vehicle.dynamics import EgoState

# ---- IDM and MOBIL: highway-env's values, read from its class (one owner) ---------------------
IDM_ACCEL = IDMVehicle.COMFORT_ACC_MAX
"""IDM maximum (comfortable) acceleration, m/s^2 (highway-env: 3)."""
IDM_DECEL = -IDMVehicle.COMFORT_ACC_MIN
"""IDM comfortable deceleration ``b``, m/s^2 (highway-env: 5)."""
IDM_TIME_GAP = IDMVehicle.TIME_WANTED
"""IDM desired time gap, s (highway-env: 1.5)."""
IDM_DELTA = IDMVehicle.DELTA
"""IDM exponent of the free-road term (highway-env: 4)."""
MAX_ACCEL = IDMVehicle.ACC_MAX
"""Largest acceleration, m/s^2 (highway-env: 6)."""
MOBIL_GAIN = IDMVehicle.LANE_CHANGE_MIN_ACC_GAIN
"""MOBIL: least acceleration gain that makes a lane change worth it, m/s^2 (highway-env: 0.2)."""
MOBIL_SAFE_BRAKING = IDMVehicle.LANE_CHANGE_MAX_BRAKING_IMPOSED
"""MOBIL: most braking a lane change may impose on the new follower, m/s^2 (highway-env: 2)."""
MOBIL_POLITENESS = IDMVehicle.POLITENESS
"""MOBIL politeness (highway-env: 0, the followers' gains do not count)."""
LANE_CHANGE_DELAY = IDMVehicle.LANE_CHANGE_DELAY
"""Time between two lane-change decisions of a vehicle, s (highway-env: 1)."""

# ---- our values -------------------------------------------------------------------------------
JAM_GAP = 2.0
"""IDM jam distance between bumpers, m (town traffic; highway-env's is 5 m plus a car length)."""
MAX_DECEL = 8.0
"""Hardest braking, m/s^2 (about the tyres' mu * g; IDM asks for it only in emergencies)."""
DESIRED_SPEED = 8.0
"""Mean desired speed of a vehicle on a straight, m/s (about 30 km/h; each vehicle +- 20 %)."""
CURVE_ACCEL = 2.5
"""Lateral acceleration a vehicle allows itself in curves, m/s^2."""
CURVE_DECEL = 2.0
"""Deceleration with which a vehicle plans to reach a curve's speed, m/s^2."""
VEHICLE_LENGTH = 4.6
"""Length of a traffic vehicle, m (a mid-size car)."""
VEHICLE_WIDTH = 1.9
"""Width of a traffic vehicle, m."""
LANE_CHANGE_RATE = 1.2
"""Lateral speed of a lane change, m/s (a 3.5 m lane in about 3 s)."""
LANE_CHANGE_END = 25.0
"""No lane change is started this close to a lane's end, m."""
STOP_MARGIN = 3.0
"""A vehicle waiting for its junction passage stops with its front this far before the lane's end, m
(behind the crosswalk 2 m before it, :data:`town_gym.road_users.pedestrians.CROSSWALK_SETBACK`)."""
APPROACH = 12.0
"""A passage is asked for this far (plus the braking distance) before the junction, m."""
CONFLICT_PARALLEL = 3.0
"""Junction lanes closer than this (centre to centre, running side by side) conflict, m."""
CONFLICT_CROSSING = 5.2
"""Junction lanes closer than this at an angle above 20 deg conflict, m (a car's diagonal)."""
FORK_SKIP = 8.0
"""Two lanes forking from one lane are compared only beyond this arc length, m."""
SPAWN_RADIUS = 80.0
"""Traffic is kept at the set density on the lanes within this distance of the ego, m."""
SPAWN_INNER = 50.0
"""After reset, vehicles appear only this far from the ego or farther, m (not in its near view)."""
DESPAWN_RADIUS = 100.0
"""Vehicles farther than this from the ego are removed, m."""
STUCK_TIME = 60.0
"""A vehicle stopped this long and farther than ``SPAWN_INNER`` from the ego is removed, s."""
SPAWN_EVERY = 10
"""Steps between two spawn searches."""
SAMPLE_STEP = 2.0
"""Spacing of the lane samples the spawn search draws from, m."""
GRID_CELL = 40.0
"""Cell of the spawn grid, m."""
JUNCTION_CELL = 4.0
"""Cell of the map of where junction lanes lie, m: the ego's front is looked up on the lanes only in
the cells it marks (elsewhere no junction lane can contain it)."""
LEVEL_ANGLE = math.radians(30.0)
"""Ordinary lanes crossing at more than this angle are on different levels (an overpass)."""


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


class Vehicle(RoadUser):
    """A traffic vehicle: a place on the lane graph, its speed and its plan."""

    __slots__ = ("rec", "s", "lat", "lat_rate", "v0", "path", "plan_len", "prev", "old_lane", "timer",
                 "stopped", "passage", "granted", "dead_end")

    def __init__(self, uid: int, rec: LaneRec, s: float, speed: float, v0: float, timer: float) -> None:
        super().__init__(uid, "vehicle", VEHICLE_LENGTH, VEHICLE_WIDTH, 1.5, -1)
        self.lane = rec.id
        self.rec = rec  # the record of ``lane`` (the two change together)
        self.s = s
        self.speed = speed
        self.v0 = v0
        self.lat = 0.0
        self.lat_rate = 0.0
        self.path: list = []  # the records of the planned lanes after ``lane``
        self.plan_len = 0.0  # their total length, m
        self.prev = None  # the record of the lane the rear may still be on
        self.old_lane = None  # the record of the lane a lane change started from
        self.timer = timer  # s since the last lane-change decision
        self.stopped = 0.0  # s at rest
        self.passage: list = []  # records of the junction lanes asked for or held (in order)
        self.granted = False
        self.dead_end = False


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


_IDM_BRAKE_TERM = 2.0 * math.sqrt(IDM_ACCEL * IDM_DECEL)  # IDM's 2 sqrt(a b), m/s^2
_TWO_CURVE_DECEL = 2.0 * CURVE_DECEL  # m/s^2, in v^2 / (2 b) (the same product the formulas wrote)
_TWO_IDM_DECEL = 2.0 * IDM_DECEL  # m/s^2


def _idm(v: float, v_des: float, gap: float, v_lead: float) -> float:
    """IDM acceleration, m/s^2, with a leader ``gap`` m ahead (bumper to bumper) at ``v_lead`` m/s."""
    a = IDM_ACCEL * (1.0 - (v / v_des) ** IDM_DELTA) if v_des > 0.1 else -IDM_ACCEL
    if gap < math.inf:
        star = JAM_GAP + v * IDM_TIME_GAP + v * (v - v_lead) / _IDM_BRAKE_TERM
        g = max(gap, 0.05)
        if star > 0.0:
            a -= IDM_ACCEL * (star / g) ** 2
    return a


idm_acceleration = _idm  # the route follower brakes by the same law


def _cross_check(v: Vehicle, what: str, inline: object, called: object) -> None:
    """Raise if :meth:`Traffic._drive`'s inline copy of a helper gave another result than the helper."""
    if inline != called:
        raise AssertionError(f"vehicle {v.id} on {v.lane}: inline {what} {inline} != {called} (helper)")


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


def _cell_key(ix: int, iy: int) -> int:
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
        """Keys (:func:`_cell_key`) of the :data:`JUNCTION_CELL` cells a junction lane's surface may touch.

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
                    cells.update(_cell_key(i, j) for i in range(ix0, ix1 + 1) for j in range(iy0, iy1 + 1))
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


class Traffic:
    """The other road users of one env: vehicles (this module) and pedestrians (``pedestrians.py``).

    Args:
        density: vehicles per km of lane near the ego (0: no vehicles).
        crowd: the pedestrians (a :class:`town_gym.road_users.pedestrians.Crowd`), or None for none. The
            caller builds it: pedestrians are built on this module, so this module does not import
            them back.
    """

    def __init__(self, density: float, crowd: Crowd | None = None) -> None:
        self.density = float(density)
        self._roads: dict = {}
        self.roads: TownRoads | None = None
        self.vehicles: list[Vehicle] = []
        self.road_users: tuple[RoadUser, ...] = ()
        self.ego_granted = True
        self._ego_signal: frozenset | None = None
        self._ego_claim: frozenset = frozenset()
        self._ego_arrival = -1
        self._arrival: dict = {}
        self._ego_lanes: list = []
        self._occ: dict = {}
        self._t = 0
        self._next_id = 0
        self.rng: np.random.Generator | None = None
        self.crowd = crowd
        #: When True, :meth:`_drive` also calls :meth:`_leader`, :func:`_idm` and :meth:`_pose` for
        #: every vehicle and raises if its inline copies of them give another result (tests).
        self.cross_check = False

    # ---- episode --------------------------------------------------------------------------------
    def reset(self, town: Town, ego: EgoState, rng: np.random.Generator) -> None:
        """Fill the lanes near the ego for a new episode (draws from the env's seeded ``rng``)."""
        roads = self._roads.get(town.name)
        if roads is None or roads.town is not town:
            roads = self._roads[town.name] = TownRoads(town)
        self.roads = roads
        self.rng = rng
        self.vehicles = []
        self._arrival = {}
        self._ego_claim = frozenset()
        self._ego_arrival = -1
        self.ego_granted = True
        self._ego_signal = None
        self._t = 0
        self._next_id = 0
        self._locate_ego(ego)
        if self.crowd is not None:  # first: the last episode's walkers must not stand in the spawn's way
            self.crowd.reset(roads, ego, rng)
        if self.density > 0.0:
            self._spawn(ego, inner=0.0)
        self._publish()

    def step(self, ego: EgoState, dt: float) -> None:
        """Advance every road user by ``dt`` s around the ego's new state."""
        self._t += 1
        self._locate_ego(ego)
        held: dict = defaultdict(list)
        self._grant(ego, held, self._build_occupancy(ego, held))
        if self._drive(dt):
            self.vehicles = [v for v in self.vehicles if not v.dead_end]
        if self.crowd is not None:
            self.crowd.step(self, ego, dt)
        if self._t % SPAWN_EVERY == 0:
            self._despawn(ego)
            if self.density > 0.0:
                self._spawn(ego, inner=SPAWN_INNER)
        self._publish()

    def signal(self, lanes) -> None:
        """The ego's turn signal: the junction lanes it means to take (``None``: not signalling).

        Without a signal the ego asks at a junction for every lane it could take; with one, only
        for those of them it signalled (where none of them is reachable, for all). Cleared at reset.

        Args:
            lanes: lane ids (e.g. the route's junction lanes) or ``None``.
        """
        self._ego_signal = None if lanes is None else frozenset(tuple(lid) for lid in lanes)

    def add_vehicle(self, lane: LaneId, s: float, speed: float, desired_speed: float) -> Vehicle:
        """Put a vehicle on a lane (scenarios, tests); it then drives by the rules above.

        Args:
            lane: the lane, which must be in the current town.
            s: arc length of its centre on the lane, m.
            speed: its speed, m/s.
            desired_speed: its IDM desired speed, m/s (0: it brakes to a stop at 3 m/s^2).

        Returns:
            The vehicle (change ``desired_speed`` later through its ``v0`` attribute).
        """
        if self.roads is None:
            raise RuntimeError("add_vehicle() before reset(): reset the env first")
        lane = tuple(lane)
        if lane not in self.roads.length:
            raise ValueError(f"{self.roads.town.name} has no lane {lane!r}")
        v = Vehicle(self._next_id, self.roads.rec[lane], float(s), float(speed), float(desired_speed), 0.0)
        self._next_id += 1
        self._plan(v, 60.0)
        self._pose(v)
        self.vehicles.append(v)
        self._publish()
        return v

    def _publish(self) -> None:
        if self.crowd is None:
            self.road_users = tuple(self.vehicles)
        else:
            self.road_users = (*self.vehicles, *self.crowd.walkers)

    def interacts(self, ego_lane: LaneId | None, user: RoadUser) -> bool:
        """Whether the ego on ``ego_lane`` and ``user`` are on one level (a box overlap is a collision)."""
        if ego_lane is None or user.lane is None or self.roads is None:
            return True
        return user.lane not in self.roads.other_level.get(ego_lane, ())

    # ---- the ego on the lane graph ------------------------------------------------------------
    def _locate_ego(self, ego: EgoState) -> None:
        index = self.roads.town.lane_index
        junction = self.roads.junction
        c, s = math.cos(ego.yaw), math.sin(ego.yaw)
        hl = 0.5 * ego.length
        lanes = index.locate(ego.x, ego.y)
        self._ego_lanes = lanes
        on = {lid for lid, _, _ in lanes if lid in junction}
        fx, fy = ego.x + hl * c, ego.y + hl * s  # the front, which enters first
        cell = _cell_key(math.floor(fx / JUNCTION_CELL), math.floor(fy / JUNCTION_CELL))
        if cell in self.roads.junction_cells:
            on.update(lid for lid in index.lanes_at(fx, fy) if lid in junction)
        self._ego_junction = frozenset(on)

    def _build_occupancy(self, ego: EgoState, held: dict | None = None) -> list:
        """Lane record -> list of ``(rear s, front s, speed along the lane, id)`` of everything on it.

        Args:
            ego: the ego's state.
            held: when given (a ``defaultdict(list)``), also filled, in the same pass over the
                vehicles, with what :meth:`_grant` holds against requests: junction lane record ->
                ``[(id, rear s on it)]`` of the vehicles on it and the lanes of granted passages.

        Returns:
            With ``held``: the waiting requests ``(arrival step, id, vehicle)``; else empty.
        """
        occ: dict = defaultdict(list)  # keyed by lane record
        pending: list = []
        arrival = self._arrival
        now = self._t
        far = -math.inf  # "rear" of a lane that is held but not entered yet: the whole lane
        for v in self.vehicles:
            rec = v.rec
            prev = v.prev
            s = v.s
            hl = 0.5 * v.length
            rear = s - hl
            vid = v.id
            entry = (rear, s + hl, v.speed, vid)
            occ[rec].append(entry)
            if rear < 0.0 and prev is not None:
                p = prev.length
                occ[prev].append((rear + p, s + hl + p, v.speed, vid))
            if v.old_lane is not None:
                occ[v.old_lane].append(entry)
            if held is not None:
                if rec.junction:
                    held[rec].append((vid, rear))
                if rear < 0.0 and prev is not None and prev.junction:
                    held[prev].append((vid, rear + prev.length))
                passage = v.passage
                if passage:
                    if v.granted:
                        for r in passage:
                            if r is not rec:
                                held[r].append((vid, far))
                    else:
                        pending.append((arrival.get(vid, now), vid, v))
        hl = 0.5 * ego.length
        recs = self.roads.rec
        for lid, s, _ in self._ego_lanes:
            rec = recs[lid]
            g = rec.geom
            heading = g[5] if g[0] == 0 else lane_pose(g, s, 0.0)[2]
            va = ego.speed * math.cos(ego.yaw - heading)
            if va > -1.0:  # not driving against the lane
                occ[rec].append((s - hl, s + hl, va, -1))
        if self.crowd is not None:
            for lid, s in self.crowd.obstacles():
                occ[recs[lid]].append((s - 0.5, s + 0.5, 0.0, -2))
        self._occ = occ
        return pending

    # ---- junctions ----------------------------------------------------------------------------
    def _grant(self, ego: EgoState, held: dict, pending: list) -> None:
        """First come, first served grants of junction passages (the ego's included).

        Args:
            ego: the ego's state.
            held: what the vehicles hold (from :meth:`_build_occupancy`); the requests are added.
            pending: the vehicles' waiting requests (from :meth:`_build_occupancy`).
        """
        claim = self._ego_request(ego)
        if not claim and not pending:
            self.ego_granted = True  # nobody waits: nothing to decide
            return
        zones = self.roads.zone_ends
        recs = self.roads.rec
        town = self.roads.town
        far = -math.inf  # "rear" of a lane that is held but not entered yet: the whole lane
        hl = 0.5 * ego.length
        for lid in self._ego_junction:  # the ego's rear on them: looked up when a request needs it
            held[recs[lid]].append((-1, None))
        ego_rear: dict = {}
        if claim:
            pending.append((self._ego_arrival, -1, None))
            claim = tuple(recs[lid] for lid in claim)
        pending.sort()  # first come; ties: lower id (ids are unique: the vehicles are never compared)
        self.ego_granted = True
        held_get = held.get
        for _, uid, v in pending:
            lanes = claim if v is None else tuple(v.passage)
            free = True
            for c, zone_end in zones(lanes):
                hs = held_get(c)
                if hs:
                    for who, rear in hs:
                        if who == uid:
                            continue
                        if rear is None:
                            rear = ego_rear.get(c)
                            if rear is None:
                                rear = ego_rear[c] = town.lane_coordinates(c.id, ego.x, ego.y)[0] - hl
                        if rear < zone_end:  # not yet clear of the conflict zone
                            free = False
                            break
                    if not free:
                        break
            if v is None:
                self.ego_granted = free
            else:
                v.granted = free
            for r in lanes:  # granted or not, later requests wait behind it
                held[r].append((uid, far))

    def _ego_request(self, ego: EgoState) -> frozenset:
        """The ego's request: every junction lane it can reach from where it is (see the module doc)."""
        roads = self.roads
        if self._ego_junction:
            claim = frozenset().union(*(roads.reachable(lid) for lid in self._ego_junction))
        else:
            claim = frozenset()
            stop = APPROACH + ego.speed * ego.speed / (2.0 * IDM_DECEL) + 0.5 * ego.length
            for lid, s, _ in self._ego_lanes:
                if roads.length[lid] - s < stop:
                    claim = claim | roads.reachable(lid)
        if claim and self._ego_signal is not None and claim & self._ego_signal:
            claim = claim & self._ego_signal
        if claim and self._ego_arrival < 0:
            self._ego_arrival = self._t
        elif not claim:
            self._ego_arrival = -1
        self._ego_claim = claim
        return claim

    # ---- one vehicle --------------------------------------------------------------------------
    def _plan(self, v: Vehicle, ahead: float) -> None:
        """Extend the plan to ``ahead`` m past the vehicle and past any junction it enters."""
        dist = v.rec.length - v.s + v.plan_len
        last = v.path[-1] if v.path else v.rec
        while dist < ahead or last.junction:
            nxt = last.succ
            if not nxt:
                return
            last = nxt[int(self.rng.integers(len(nxt)))] if len(nxt) > 1 else nxt[0]
            v.path.append(last)
            dist += last.length
            v.plan_len += last.length

    def _leader(self, v: Vehicle, lane: LaneRec, s: float, ahead: float,
                path: Sequence) -> tuple[float, float, int]:
        """``(gap, leader speed, leader id)`` of the nearest thing ahead on ``lane`` then ``path`` (records).

        The id is -1 for the ego and -3 for the line of a junction passage not granted yet.
        """
        occ_get = self._occ.get
        vid = v.id
        front = s + 0.5 * v.length
        best, spd, who = math.inf, 0.0, 0
        two_s = 2.0 * s
        for rear, fr, sp, uid in occ_get(lane, ()):
            if uid != vid and rear + fr > two_s:  # its centre is ahead of ours
                g = rear - front
                if g < best:
                    best, spd, who = g, sp, uid
        if v.passage and not v.granted and path and path[0].junction:
            g = lane.length - STOP_MARGIN - front
            if g < best:
                best, spd, who = g, 0.0, -3
        if best < math.inf:
            return best, spd, who
        base = lane.length - front  # gap to the start of the next lane
        for rec in path:
            if base > ahead:
                break
            entries = occ_get(rec)
            if entries:
                for rear, _, sp, uid in entries:
                    if uid != vid and base + rear < best:
                        best, spd, who = base + rear, sp, uid
                if best < math.inf:
                    return best, spd, who
            base += rec.length
        return math.inf, 0.0, 0

    def _drive(self, dt: float) -> bool:
        """Move every vehicle by ``dt`` s; True when one of them left the town (a dead end).

        Each vehicle extends its plan, asks for the junction passage ahead, follows its leader by
        IDM with its desired speed (its own, capped by the curves ahead), may change lanes (MOBIL)
        and moves along its lanes. The leader search (:meth:`_leader` on the vehicle's own lane and
        plan), :func:`_idm` and :meth:`_pose` are written out here with the same arithmetic in the
        same order (the trajectories are bit-identical to calling them): this runs for every
        vehicle every step, and the calls were a large part of its cost. With ``cross_check`` on,
        each inline result is compared with the call's.
        """
        check = self.cross_check
        occ_get = self._occ.get
        arrival = self._arrival
        now = self._t
        inf = math.inf
        dead = False
        for v in self.vehicles:
            rec = v.rec
            length = rec.length
            s = v.s
            speed = v.speed
            path = v.path
            ahead = 30.0 + speed * speed / _TWO_CURVE_DECEL
            reach = ahead + APPROACH
            if length - s + v.plan_len < reach or (path[-1] if path else rec).junction:
                self._plan(v, reach)
            next_junction = bool(path) and path[0].junction
            hl = 0.5 * v.length
            passage = v.passage
            # ask for the junction passage ahead when near
            if next_junction and not passage and not rec.junction:
                stop = APPROACH + speed * speed / _TWO_IDM_DECEL
                if length - s < stop + hl:
                    passage = []
                    for r in path:
                        if not r.junction:
                            break
                        passage.append(r)
                    v.passage = passage
                    v.granted = False
                    arrival[v.id] = now
            # the leader (as _leader(v, rec, s, ahead, path))
            vid = v.id
            front = s + hl
            gap, v_lead, who = inf, 0.0, 0
            entries = occ_get(rec)
            if entries:
                two_s = 2.0 * s
                for rear, fr, sp, uid in entries:
                    if uid != vid and rear + fr > two_s:  # its centre is ahead of ours
                        g = rear - front
                        if g < gap:
                            gap, v_lead, who = g, sp, uid
            if next_junction and passage and not v.granted:
                g = length - STOP_MARGIN - front
                if g < gap:
                    gap, v_lead, who = g, 0.0, -3
            if gap == inf:
                base = length - front  # gap to the start of the next lane
                for r in path:
                    if base > ahead:
                        break
                    entries = occ_get(r)
                    if entries:
                        for rear, _, sp, uid in entries:
                            if uid != vid and base + rear < gap:
                                gap, v_lead, who = base + rear, sp, uid
                        if gap < inf:
                            break
                    base += r.length
            if check:
                _cross_check(v, "leader", (gap, v_lead, who), self._leader(v, rec, s, ahead, path))
            # the desired speed: its own, capped by the curves on the plan (reached at CURVE_DECEL)
            des = v.v0
            if rec.vmax < des:
                des = rec.vmax
            d = length - s
            for r in path:
                vm = r.vmax
                if vm < des:
                    rest = d - hl
                    if rest < 0.0:
                        rest = 0.0
                    cap = math.sqrt(vm * vm + _TWO_CURVE_DECEL * rest)
                    if cap < des:
                        des = cap
                d += r.length
                if d > 60.0:
                    break
            # IDM (as _idm(speed, des, gap, v_lead))
            a = IDM_ACCEL * (1.0 - (speed / des) ** IDM_DELTA) if des > 0.1 else -IDM_ACCEL
            if gap < inf:
                star = JAM_GAP + speed * IDM_TIME_GAP + speed * (speed - v_lead) / _IDM_BRAKE_TERM
                if star > 0.0:
                    a -= IDM_ACCEL * (star / (gap if gap >= 0.05 else 0.05)) ** 2
            if check:
                _cross_check(v, "IDM acceleration", a, _idm(speed, des, gap, v_lead))
            timer = v.timer
            if timer >= LANE_CHANGE_DELAY and v.lat == 0.0:
                timer = 0.0
                self._mobil(v, a, des)
                if v.rec is not rec:  # changed lanes: the new lane's values
                    rec = v.rec
                    length = rec.length
                    s = v.s
            v.timer = timer + dt
            if a > MAX_ACCEL:
                a = MAX_ACCEL
            elif a < -MAX_DECEL:
                a = -MAX_DECEL
            new = speed + a * dt
            if not new > 0.0:
                new = 0.0
            ds = 0.5 * (speed + new) * dt
            if who != -1 and gap < inf and ds > gap - 0.3:  # never into the thing ahead (but the ego)
                ds = gap - 0.3
                if not ds > 0.0:
                    ds = 0.0
                if v_lead < new:
                    new = v_lead
            v.speed = new
            v.stopped = v.stopped + dt if new < 0.1 else 0.0
            s += ds
            lat = v.lat
            if lat != 0.0:
                step = LANE_CHANGE_RATE * dt
                lat = v.lat = 0.0 if abs(lat) <= step else lat - math.copysign(step, lat)
                v.lat_rate = 0.0 if lat == 0.0 else -math.copysign(LANE_CHANGE_RATE, lat)
                if abs(lat) < 0.8:  # clear of the old lane (0.95 m half width, 1.75 m half lane)
                    v.old_lane = None
            if s > length:
                path = v.path
                passage = v.passage
                while s > length:
                    s -= length
                    v.prev = rec
                    if rec in passage:
                        passage.remove(rec)
                    if not path:
                        v.lane, v.rec, v.s = rec.id, rec, s
                        v.dead_end = dead = True
                        break
                    rec = path.pop(0)
                    length = rec.length
                    v.plan_len -= length
                if v.dead_end:
                    continue
                v.lane, v.rec = rec.id, rec
            v.s = s
            if not v.passage:  # every lane of the passage left (the rear on it still counts as occupying)
                v.granted = False
            # the pose (as _pose(v))
            geom = rec.geom
            if geom[0] == 0:
                _, x0, y0, ux, uy, h = geom
                v.x, v.y = x0 + s * ux - lat * uy, y0 + s * uy + lat * ux
            else:
                v.x, v.y, h = lane_pose(geom, s, lat)
            rate = v.lat_rate
            v.yaw = h + (math.atan2(rate, new) if rate and new > 0.5 else 0.0)
            if check:
                inline = (v.x, v.y, v.yaw)
                self._pose(v)
                _cross_check(v, "pose", inline, (v.x, v.y, v.yaw))
        return dead

    def _pose(self, v: Vehicle) -> None:
        x, y, h = lane_pose(v.rec.geom, v.s, v.lat)
        v.x, v.y = x, y
        v.yaw = h + (math.atan2(v.lat_rate, v.speed) if v.lat_rate and v.speed > 0.5 else 0.0)

    def _mobil(self, v: Vehicle, a_now: float, des: float) -> None:
        """highway-env's MOBIL decision between the parallel lanes of the vehicle's road piece."""
        rec = v.rec
        sides = rec.side
        if sides is None or v.speed < 1.0 or v.passage:
            return
        length = rec.length
        if v.s < 5.0 or length - v.s < LANE_CHANGE_END:
            return
        for k, target in enumerate(sides):
            if target is None or (not target.succ and rec.succ):
                continue
            st = v.s * target.length / length
            gap, v_lead, _ = self._leader(v, target, st, 60.0, ())
            if gap < JAM_GAP:
                continue
            back = self._follower(v, target, st)
            if back is not None:
                b_gap, b_speed = back
                if b_gap < JAM_GAP:
                    continue
                if _idm(b_speed, DESIRED_SPEED, b_gap, v.speed) < -MOBIL_SAFE_BRAKING:
                    continue
            a_new = _idm(v.speed, des, gap, v_lead)
            if a_new - a_now < MOBIL_GAIN:  # politeness 0: only the own gain counts
                continue
            v.old_lane = rec
            v.lane, v.rec = target.id, target
            v.s = st
            v.lat = (1.0 if k == 1 else -1.0) * 3.5  # the old lane is left (right) of the new one
            v.path = []
            v.plan_len = 0.0
            return

    def _follower(self, v: Vehicle, lane: LaneRec, s: float) -> tuple[float, float] | None:
        """``(gap, speed)`` of the nearest thing behind ``s`` on ``lane`` (a record; that lane only)."""
        rear = s - 0.5 * v.length
        best = None
        for r, fr, sp, uid in self._occ.get(lane, ()):
            if uid == v.id or r + fr > 2.0 * s:  # its centre is ahead of ours: not a follower
                continue
            g = rear - fr
            if best is None or g < best[0]:
                best = (g, sp)
        return best

    # ---- spawning -----------------------------------------------------------------------------
    def _despawn(self, ego: EgoState) -> None:
        keep = []
        for v in self.vehicles:
            d = math.hypot(v.x - ego.x, v.y - ego.y)
            if d > DESPAWN_RADIUS or (v.stopped > STUCK_TIME and d > SPAWN_INNER):
                continue
            keep.append(v)
        self.vehicles = keep

    def lane_km_near(self, x: float, y: float) -> float:
        """Length of the ordinary lanes within :data:`SPAWN_RADIUS` of a point, km."""
        return len(self.roads.grid.near(x, y, SPAWN_RADIUS)) * SAMPLE_STEP / 1000.0

    def _spawn(self, ego: EgoState, inner: float) -> None:
        roads = self.roads
        block, d2 = roads.grid.block_d2(ego.x, ego.y, SPAWN_RADIUS)
        inside = d2 <= SPAWN_RADIUS * SPAWN_RADIUS  # the samples of grid.near(ego, SPAWN_RADIUS)
        target = int(round(self.density * int(np.count_nonzero(inside)) * SAMPLE_STEP / 1000.0))
        have = sum(1 for v in self.vehicles if math.hypot(v.x - ego.x, v.y - ego.y) <= SPAWN_RADIUS)
        if have >= target:
            return
        if inner > 0.0:
            inside &= d2 >= inner * inner
        near = np.flatnonzero(inside)  # rows of block, in grid.near's order
        if not len(near):
            return
        rng = self.rng
        self._build_occupancy(ego)
        for _ in range(3 * (target - have)):
            if have >= target:
                break
            # Python floats (the same values): numpy scalars made every test below several times slower
            x, y, k, s = block[near[int(rng.integers(len(near)))]].tolist()
            rec = roads.rec[roads.spawn_lanes[int(k)]]
            if self._blocked(x, y, ego):
                continue
            v0 = DESIRED_SPEED * float(rng.uniform(0.8, 1.2))
            probe = Vehicle(self._next_id, rec, s, 0.0, v0, float(rng.uniform(0.0, LANE_CHANGE_DELAY)))
            self._plan(probe, 40.0 + APPROACH)
            gap, v_lead, _ = self._leader(probe, rec, s, 40.0, probe.path)
            speed = min(v0, rec.vmax, max(0.0, (gap - JAM_GAP) / IDM_TIME_GAP))
            back = self._follower(probe, rec, s)
            if back is not None and back[0] < JAM_GAP + back[1] * IDM_TIME_GAP:
                continue
            if gap < JAM_GAP:
                continue
            probe.speed = speed  # the fastest at which IDM is at ease behind the thing ahead
            self._pose(probe)
            self._next_id += 1
            self.vehicles.append(probe)
            hl = 0.5 * probe.length
            self._occ[rec].append((s - hl, s + hl, speed, probe.id))
            have += 1

    def _blocked(self, x: float, y: float, ego: EgoState) -> bool:
        """Whether a new vehicle at ``(x, y)`` would be within 8 m of another road user or the ego."""
        if math.hypot(x - ego.x, y - ego.y) < 8.0 + 0.5 * ego.length:
            return True
        for v in self.vehicles:
            if abs(v.x - x) < 8.0 and abs(v.y - y) < 8.0:
                return True
        return False
