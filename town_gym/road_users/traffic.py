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

The lane graph the vehicles live on (lane records, conflict sets, levels, the curve speed cap with
``CURVE_ACCEL``) is :mod:`town_gym.road_users.lane_graph`; the IDM law and its constants are
:mod:`town_gym.vehicle.behavior`'s, shared with the route follower.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from highway_env.vehicle.behavior import IDMVehicle

from town_gym.road_users.lane_graph import (
    JUNCTION_CELL,
    SAMPLE_STEP,
    LaneRec,
    RoadUser,
    TownRoads,
    cell_key,
    lane_pose,
)
from town_gym.vehicle.behavior import (
    IDM_ACCEL,
    IDM_BRAKE_TERM,
    IDM_DECEL,
    IDM_DELTA,
    IDM_TIME_GAP,
    JAM_GAP,
    STOP_MARGIN,
    idm_acceleration,
)

if TYPE_CHECKING:  # pragma: no cover
    from town_gym.road.town import LaneId, Town
    from town_gym.road_users.pedestrians import Crowd
    from town_gym.vehicle.dynamics import EgoState

# ---- MOBIL and the acceleration limit: highway-env's values, read from its class (one owner) ----
# (the IDM's are town_gym.vehicle.behavior's, shared with the route follower)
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
MAX_DECEL = 8.0
"""Hardest braking, m/s^2 (about the tyres' mu * g; IDM asks for it only in emergencies)."""
DESIRED_SPEED = 8.0
"""Mean desired speed of a vehicle on a straight, m/s (about 30 km/h; each vehicle +- 20 %)."""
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
APPROACH = 12.0
"""A passage is asked for this far (plus the braking distance) before the junction, m."""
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


_TWO_CURVE_DECEL = 2.0 * CURVE_DECEL  # m/s^2, in v^2 / (2 b) (the same product the formulas wrote)
_TWO_IDM_DECEL = 2.0 * IDM_DECEL  # m/s^2


def _cross_check(v: Vehicle, what: str, inline: object, called: object) -> None:
    """Raise if :meth:`Traffic._drive`'s inline copy of a helper gave another result than the helper."""
    if inline != called:
        raise AssertionError(f"vehicle {v.id} on {v.lane}: inline {what} {inline} != {called} (helper)")








class Traffic:
    """The other road users of one env: vehicles (this module) and pedestrians (``pedestrians.py``).

    Args:
        density: vehicles per km of lane near the ego (0: no vehicles).
        crowd: the pedestrians (a :class:`town_gym.road_users.pedestrians.Crowd`), or None for none. The
            caller builds it; each step hands it the vehicles and the lanes' occupancy.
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
        #: When True, :meth:`_drive` also calls :meth:`_leader`, :func:`idm_acceleration` and
        #: :meth:`_pose` for every vehicle and raises if its inline copies of them give another result
        #: (tests).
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
            self.crowd.step(self.vehicles, self._occ, ego, dt)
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
        cell = cell_key(math.floor(fx / JUNCTION_CELL), math.floor(fy / JUNCTION_CELL))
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
        plan), :func:`idm_acceleration` and :meth:`_pose` are written out here with the same
        arithmetic in the same order (the trajectories are bit-identical to calling them): this runs
        for every vehicle every step, and the calls were a large part of its cost. With ``cross_check`` on,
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
            # IDM (as idm_acceleration(speed, des, gap, v_lead))
            a = IDM_ACCEL * (1.0 - (speed / des) ** IDM_DELTA) if des > 0.1 else -IDM_ACCEL
            if gap < inf:
                star = JAM_GAP + speed * IDM_TIME_GAP + speed * (speed - v_lead) / IDM_BRAKE_TERM
                if star > 0.0:
                    a -= IDM_ACCEL * (star / (gap if gap >= 0.05 else 0.05)) ** 2
            if check:
                _cross_check(v, "IDM acceleration", a, idm_acceleration(speed, des, gap, v_lead))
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
                if idm_acceleration(b_speed, DESIRED_SPEED, b_gap, v.speed) < -MOBIL_SAFE_BRAKING:
                    continue
            a_new = idm_acceleration(v.speed, des, gap, v_lead)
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
