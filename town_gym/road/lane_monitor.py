"""The lane monitor: the ego's lane status, off-road, wrong lane and lane-invasion events.

Definitions (the ego is the oriented bounding box of :class:`town_gym.vehicle.dynamics.EgoState`; its
*centre* is ``(x, y)``; "a lane's surface" is the set of points with ``0 <= s <= lane length``
and ``|lateral| <= width / 2`` in the lane's coordinates, as returned by ``Town.lanes_at``):

- **off-road**: the ego centre lies on no lane surface.
- **wrong lane**: the ego centre lies on at least one lane surface, and on none whose direction
  at that point is within 90 deg of the ego's heading (``cos(yaw - lane heading) > 0``). Driving
  against the traffic of a lane, or across a road at right angles, is wrong-lane; off-road is
  not.
- **lane invasion** (CARLA 0.9.15's lane-invasion sensor, ``LaneInvasionSensor.cpp`` and
  ``LaneCrossingCalculator.cpp``; every difference is listed in ``docs/metrics.md``): every
  step each of the four bounding-box corners is placed on a lane: the ego's current lane (the
  lane under the centre best aligned with its heading) when the corner lies within that lane's
  width, else the lane it was on if it still lies on it, else the lane under it with the
  nearest centre line among those running parallel or anti-parallel (within 45 deg) to the
  current lane (lanes crossing at a larger angle are another road: the Town04 overpass), else
  *off-road*. A corner **crosses a boundary** when its lane changes between two lanes that are
  neither the same nor in sequence (one continues the other, up to two lane pieces apart), or
  when it enters or leaves the road; nothing is crossed while it stays off-road, or when either
  lane is a junction lane (``Town.junction_lanes``: CARLA's junctions carry no markings and
  its sensor skips them); for an off-road corner the lane it left stands in for CARLA's
  closest lane. A step with at least one crossing is **one lane-invasion event**, as CARLA
  emits one event per tick listing every marking crossed (``LaneMonitor.crossings`` holds that
  step's number of crossings). So a lane change is up to four events (each corner crosses the
  marking on its own step unless two cross together), a corner that goes over a line and back
  is two, crossing the double yellow line or the road edge counts, and the mark's type is not
  looked at (CARLA reports ``NONE`` boundaries too). The starting pose is no event.

Off-road and wrong lane end the episode after their timers (:mod:`town_gym.task.termination`).

**Levels** (the real towns' bridges and overpasses): the ego's height is that of its current lane
where it is (``LaneState.z``; at the start the route's first lane's), and every look-up above keeps
only the lanes within ``town.LEVEL_TOLERANCE`` of it (:meth:`Town.lanes_near_height`). A deck
over the ego's road is not under it, and a car that drives off a deck's edge is off-road, not on
the road below. Off-road, the ego keeps the height it had on its last lane.
"""

from __future__ import annotations

import math

from highway_env.road.lane import CircularLane, StraightLane

_EDGE_MARGIN = 0.5  # m; corners within this of the lane edge (first-order estimate) are checked exactly
_PARALLEL_COS = math.cos(math.radians(45.0))  # lanes within 45 deg of the current one, either way: same road
_SEQUENCE_HOPS = 2  # lane pieces apart that still count as one lane continuing the other


class LaneState:
    """The ego's relation to the lanes at the current step (updated in place every step).

    Attributes:
        lane: the current lane (the lane under the ego centre best aligned with its heading;
            on a tie the previous lane, then the smallest ``|lat|``), ``None`` off-road.
        s: longitudinal coordinate on ``lane``, m.
        lat: lateral coordinate on ``lane``, m, positive left.
        heading: lane heading at ``s``, rad.
        half_width: half the lane width at ``s``, m.
        off_road: the off-road indicator.
        wrong_lane: the wrong-lane indicator.
        z: the ego's height, m: its lane's at ``s`` (off-road: the last lane's); None before it
            is known (a flat town: always 0).
    """

    __slots__ = ("lane", "s", "lat", "heading", "half_width", "off_road", "wrong_lane", "z")

    def __init__(self) -> None:
        self.lane = None
        self.s = 0.0
        self.lat = 0.0
        self.heading = 0.0
        self.half_width = 0.0
        self.off_road = True
        self.wrong_lane = False
        self.z: float | None = None


class LaneMonitor:
    """Computes off-road, wrong-lane and lane-invasion events for one town (see module docstring).

    All lane queries go through the town's spatial lane index (``Town.locate``) or a closed form
    for one known lane; a bounding-box corner is only looked up when a first-order estimate puts
    it within ``_EDGE_MARGIN`` of the current lane's side edges.

    Attributes:
        state: the ego's :class:`LaneState`.
        crossings: lane boundaries crossed by the corners at the last step (CARLA's
            ``crossed_lane_markings``, one per corner and boundary); the step's invasion event
            count is 1 when it is positive.

    Args:
        town: the :class:`town_gym.road.town.Town`.
    """

    def __init__(self, town) -> None:
        self.town = town
        self.junction = town.junction_lanes
        self.state = LaneState()
        self.crossings = 0
        # per corner: its lane (None off-road) and, off-road, the lane it left (None: unknown)
        self._corner_lane: list = [None, None, None, None]
        self._corner_left: list = [None, None, None, None]
        self._lanes: dict = {}
        self._neighbours_in_sequence: dict = {}
        self._geometry: dict = {}

    def _lane(self, lane_id):
        lane = self._lanes.get(lane_id)
        if lane is None:
            lane = self._lanes[lane_id] = self.town.lane(lane_id)
        return lane

    def _lateral(self, lane_id, x: float, y: float) -> float:
        """Lateral coordinate of a point w.r.t. a lane, m (closed form for straight and circular lanes).

        Identical to highway-env's ``local_coordinates(...)[1]`` for ``StraightLane`` (the line
        extended beyond the ends) and ``CircularLane`` (the circle continued); other lane types go
        through the town's lane index.
        """
        geo = self._geometry.get(lane_id)
        if geo is None:
            lane = self._lane(lane_id)
            if type(lane) is StraightLane:
                geo = (0, float(lane.start[0]), float(lane.start[1]), float(lane.direction_lateral[0]),
                       float(lane.direction_lateral[1]))
            elif type(lane) is CircularLane:
                geo = (1, float(lane.center[0]), float(lane.center[1]), float(lane.radius),
                       float(lane.direction))
            else:
                geo = (2, 0.0, 0.0, 0.0, 0.0)
            self._geometry[lane_id] = geo
        kind, a, b, c, d = geo
        if kind == 0:
            return (x - a) * c + (y - b) * d
        if kind == 1:
            return d * (c - math.hypot(x - a, y - b))
        return self.town.lane_coordinates(lane_id, x, y)[1]

    def _in_sequence(self, a, b) -> bool:
        """Whether one lane continues the other (up to ``_SEQUENCE_HOPS`` pieces on): an end, not a side."""
        key = (a, b)
        r = self._neighbours_in_sequence.get(key)
        if r is None:
            r = self._reaches(a, b) or self._reaches(b, a)
            self._neighbours_in_sequence[key] = self._neighbours_in_sequence[(b, a)] = r
        return r

    def _reaches(self, a, b) -> bool:
        frontier = [a]
        for _ in range(_SEQUENCE_HOPS):
            frontier = [n for f in frontier for n in self.town.successors(f)]
            if b in frontier:
                return True
        return False

    def reset(self, ego, lane=None) -> LaneState:
        """Start an episode: locate the ego and its corners; the starting pose is no event.

        Args:
            ego: the start pose.
            lane: the lane the ego starts on (the route's first), which sets its height level.
        """
        self.state = LaneState()
        if lane is not None:
            self.state.z = self.town.lane_height(lane, self.town.lane_coordinates(lane, ego.x, ego.y)[0])
        self._corner_lane = [None, None, None, None]
        self._corner_left = [None, None, None, None]
        self.update(ego)
        self.crossings = 0
        return self.state

    def update(self, ego) -> int:
        """Update :attr:`state` for the ego's new pose; returns the step's invasion events (0 or 1)."""
        st = self.state
        prev = st.lane
        yaw = ego.yaw
        hits = self.town.lanes_near_height(self.town.locate(ego.x, ego.y), st.z)
        if hits:
            best = None
            best_key = None
            for lane_id, s, lat in hits:
                lane = self._lane(lane_id)
                h = lane.heading_at(s)
                aligned = math.cos(yaw - h) > 0.0
                key = (not aligned, lane_id != prev, abs(lat))
                if best_key is None or key < best_key:
                    best_key = key
                    best = (lane_id, s, lat, h, lane)
            lane_id, s, lat, h, lane = best
            st.lane = lane_id
            st.s = s
            st.lat = lat
            st.heading = h
            st.half_width = hw_lane = 0.5 * lane.width_at(s)
            st.off_road = False
            st.wrong_lane = best_key[0]
            st.z = self.town.lane_height(lane_id, s)
        else:
            lane_id, lat, h, hw_lane = None, 0.0, yaw, 0.0
            st.lane = None
            st.off_road = True
            st.wrong_lane = False
        # first-order corner lateral offsets in the current lane's frame
        sp = math.sin(yaw - h)
        cp = math.cos(yaw - h)
        hl = 0.5 * ego.length
        hw = 0.5 * ego.width
        limit = hw_lane - _EDGE_MARGIN
        corners = None
        crossings = 0
        for k, (a, b) in enumerate(((hl, hw), (hl, -hw), (-hl, -hw), (-hl, hw))):
            was = self._corner_lane[k]
            if lane_id is not None and -limit <= lat + a * sp + b * cp <= limit:
                now = lane_id
            else:
                if corners is None:
                    corners = ego.corners()
                cx, cy = corners[k]
                if lane_id is not None and abs(self._lateral(lane_id, cx, cy)) <= hw_lane:
                    now = lane_id
                else:
                    now = self._corner_lane_at(cx, cy, was, h)
            if now is None:
                if was is not None:
                    self._corner_left[k] = was
                    crossings += self._crossed(was, None)  # leaving the road
            elif was is None:
                crossings += self._crossed(self._corner_left[k], now, entering=True)
            elif was != now:
                crossings += self._crossed(was, now)
            self._corner_lane[k] = now
        self.crossings = crossings
        return 1 if crossings else 0

    def _corner_lane_at(self, x: float, y: float, was, heading: float):
        """The lane of a corner off the current lane: its previous one, else the nearest parallel one."""
        best = None
        best_lat = math.inf
        for other, s, lat in self.town.lanes_near_height(self.town.locate(x, y), self.state.z):
            if other == was:
                return was
            if abs(math.cos(self._lane(other).heading_at(s) - heading)) < _PARALLEL_COS:
                continue
            if abs(lat) < best_lat:
                best, best_lat = other, abs(lat)
        return best

    def _crossed(self, a, b, entering: bool = False) -> int:
        """1 when a corner going from lane ``a`` to lane ``b`` crosses a boundary (see module docstring).

        ``b`` is None when the corner leaves the road; ``entering`` marks a corner coming back onto
        the road at ``b`` after leaving it from ``a`` (None: it has been off-road since reset).
        """
        junction = self.junction
        if a in junction or b in junction:
            return 0
        if b is None or entering:
            return 1
        if a == b or self._in_sequence(a, b):
            return 0
        return 1
