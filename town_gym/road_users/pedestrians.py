"""Pedestrians: walkers on the sidewalks that sometimes cross the road at a junction's mouth.

Off by default (``pedestrians=0``). A deliberately simple model (``docs/traffic.md``):

- **Sidewalks.** Every ordinary lane that is the right-most of its road piece and has a sidewalk
  beside it (a ``"sidewalk"`` surface of the town :data:`SIDEWALK_OFFSET` m right of the lane's
  edge) carries a walking line along it, on that sidewalk; the sidewalk across the road is found
  by stepping left over the road until no lane is under the point.
- **Walking.** A walker goes along its line at its own speed (:data:`WALK_SPEED` +- 20 %) and
  turns round at the line's ends. Where the lane runs into a junction, the walker at that end
  crosses the road to the far sidewalk with probability :data:`CROSS_PROBABILITY` (a crosswalk
  :data:`CROSSWALK_SETBACK` m before the junction), walks on along the far side, and may cross
  back later.
- **Crossing.** A walker waits at the curb until no vehicle (the ego included) on a lane it would
  cross, or on a lane leading into one, would need more than :data:`COMFORT_BRAKING` to stop
  before the crosswalk (the ego: within its braking distance plus that margin of the crosswalk,
  whatever its heading); then it crosses at its walking speed, and vehicles stop for it (it is a
  stopped obstacle on every lane of the crosswalk until it is across). A walker that has waited
  :data:`MAX_WAIT` s gives up and turns round. A crossing walker never steps within
  :data:`WALKER_GAP` of a car standing on the crosswalk; blocked :data:`BLOCKED_TURN` s, it turns
  back.
- Walkers are :data:`WALKER_SIZE` m squares, :data:`WALKER_HEIGHT` m tall; the ego collides with
  them (the collision termination); vehicles never reach a crossing walker.
- Spawning follows the traffic's: about ``pedestrians`` walkers per km of walking line within
  :data:`SPAWN_RADIUS` of the ego, new ones only beyond :data:`SPAWN_INNER` after reset.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from town_gym.road.collision import point_in_polygon
from town_gym.road_users.lane_graph import RoadUser, SampleGrid, lane_pose

if TYPE_CHECKING:  # pragma: no cover
    from collections.abc import Sequence

    from town_gym.road_users.lane_graph import Occupancy, TownRoads
    from town_gym.vehicle.dynamics import EgoState

WALK_SPEED = 1.3
"""Mean walking speed, m/s (each walker +- 20 %)."""
CROSS_PROBABILITY = 0.5
"""Chance that a walker reaching a junction crosses the road."""
CROSSWALK_SETBACK = 2.0
"""The crosswalk lies this far before the lane's end (the junction), m."""
SIDEWALK_OFFSET = 1.8
"""Walking line: this far outside the lane's right edge (curb 0.3 m + half a 3 m sidewalk), m."""
COMFORT_BRAKING = 3.0
"""A walker does not step out if a vehicle would have to brake harder than this to stop, m/s^2."""
CROSS_CLEARANCE = 8.0
"""Besides the braking distance, vehicles this close to the crosswalk keep a walker waiting, m."""
MAX_WAIT = 20.0
"""A walker waits at most this long at the curb, s."""
WALKER_GAP = 0.3
"""A crossing walker never steps closer than this to a car (the ego included), m."""
BLOCKED_TURN = 3.0
"""A crossing walker blocked this long by a car on the crosswalk turns back, s."""
WALKER_SIZE = 0.6
"""Length and width of a walker's box, m."""
WALKER_HEIGHT = 1.75
"""Height of a walker, m."""
SPAWN_RADIUS = 60.0
"""Walkers are kept at the set density on the lines within this distance of the ego, m."""
SPAWN_INNER = 30.0
"""After reset, walkers appear only this far from the ego or farther, m."""
DESPAWN_RADIUS = 80.0
"""Walkers farther than this from the ego are removed, m."""
SAMPLE_STEP = 2.0
"""Spacing of the line samples the spawn search draws from, m."""
_CLOTHES = (0x2F4F8F, 0x8F2F2F, 0x3F7F3F, 0xC8A040, 0x603070, 0x303030, 0xD0D0D0)


class Walker(RoadUser):
    """A pedestrian on a walking line: ``s`` along the line's lane, ``lat`` across it."""

    __slots__ = ("line", "s", "lat", "dir", "v", "mode", "wait", "target")

    def __init__(self, uid: int, line: int, s: float, lat: float, direction: float, v: float,
                 color: int) -> None:
        super().__init__(uid, "pedestrian", WALKER_SIZE, WALKER_SIZE, WALKER_HEIGHT, color)
        self.line = line
        self.s = s
        self.lat = lat
        self.dir = direction
        self.v = v
        self.mode = "walk"  # "walk", "wait" (at the curb), "cross" or "stand" (placed, never moves)
        self.wait = 0.0
        self.target = lat  # the lateral offset a crossing walker walks to


class Sidewalks:
    """The walking lines of a town (computed once per town).

    Attributes:
        lines: ``(lane, near lat, far lat or None, length)`` per line: the lane it runs along, the
            lateral offsets (m, negative right) of the near and far sidewalks, the lane length (m).
        crossings: per line, ``((lane, s), ...)`` of the lanes its crosswalk crosses (empty: none).
        grid: samples of the lines for the spawn search.
    """

    def __init__(self, roads: TownRoads) -> None:
        town = roads.town
        walks = [s.polygon for s in town.surfaces if s.kind == "sidewalk"]
        boxes = [(p[:, 0].min(), p[:, 1].min(), p[:, 0].max(), p[:, 1].max()) for p in walks]

        def on_sidewalk(x: float, y: float) -> bool:
            return any(b[0] <= x <= b[2] and b[1] <= y <= b[3] and point_in_polygon(x, y, p)
                       for p, b in zip(walks, boxes, strict=True))

        self.lines: list = []
        self.crossings: list = []
        rows = []
        for lid in roads.spawn_lanes:
            a, b, i = lid
            length = roads.length[lid]
            if (a, b, i + 1) in roads.length or length < 10.0:
                continue
            hw = 0.5 * float(town.lane(lid).width_at(0.5 * length))
            near = -(hw + SIDEWALK_OFFSET)
            g = roads.geom[lid]
            if not on_sidewalk(*lane_pose(g, 0.5 * length, near)[:2]):
                continue
            far = None
            cross: tuple = ()
            nxt = roads.succ[lid]
            if nxt and all(n in roads.junction for n in nxt):
                s_c = length - CROSSWALK_SETBACK
                lat = hw
                while lat < 40.0 and town.lanes_at(*lane_pose(g, s_c, lat)[:2]):
                    lat += 0.5
                if lat < 40.0 and on_sidewalk(*lane_pose(g, s_c, lat + SIDEWALK_OFFSET - 0.25)[:2]):
                    far = lat + SIDEWALK_OFFSET - 0.25
                    hits: dict = {}
                    q = near
                    while q <= far:
                        for m, s, _ in town.locate(*lane_pose(g, s_c, q)[:2]):
                            hits.setdefault(m, s)
                        q += 0.5
                    cross = tuple(hits.items())
            k = len(self.lines)
            self.lines.append((lid, near, far, length))
            self.crossings.append(cross)
            for j in range(int(length // SAMPLE_STEP)):
                s = (j + 0.5) * SAMPLE_STEP
                x, y, _ = lane_pose(g, s, near)
                rows.append((x, y, k, s))
        self.grid = SampleGrid(rows)


class Crowd:
    """The walkers of one env (stepped by :class:`town_gym.road_users.traffic.Traffic`).

    Args:
        density: walkers per km of walking line near the ego.
    """

    def __init__(self, density: float) -> None:
        self.density = float(density)
        self._towns: dict = {}
        self.walks: Sidewalks | None = None
        self.roads: TownRoads | None = None
        self.walkers: list[Walker] = []
        self.rng: np.random.Generator | None = None
        self._t = 0
        self._next_id = 0

    def reset(self, roads: TownRoads, ego: EgoState, rng: np.random.Generator) -> None:
        """Place the walkers near the ego for a new episode."""
        walks = self._towns.get(roads.town.name)
        if walks is None or walks[0] is not roads:
            walks = self._towns[roads.town.name] = (roads, Sidewalks(roads))
        self.roads, self.walks = walks
        self.rng = rng
        self.walkers = []
        self._t = 0
        self._next_id = 0
        self._spawn(ego, 0.0)

    def add_walker(self, x: float, y: float, yaw: float) -> Walker:
        """Put a walker that stands still at a point (scenarios, tests).

        Args:
            x: position x, m.
            y: position y, m.
            yaw: facing, rad.
        """
        w = Walker(self._next_id, -1, 0.0, 0.0, 1.0, 0.0, _CLOTHES[0])
        w.mode = "stand"
        w.x, w.y, w.yaw = float(x), float(y), float(yaw)
        self._next_id += 1
        self.walkers.append(w)
        return w

    def obstacles(self) -> list:
        """``(lane, s)`` of every crosswalk point a crossing walker blocks for vehicles."""
        out = []
        for w in self.walkers:
            if w.mode == "cross":
                out.extend(self.walks.crossings[w.line])
        return out

    def step(self, vehicles: Sequence[RoadUser], occupancy: Occupancy, ego: EgoState, dt: float) -> None:
        """Move every walker by ``dt`` s.

        Args:
            vehicles: the traffic's vehicles (a crossing walker keeps its distance to them).
            occupancy: what stands on each lane (:data:`town_gym.road_users.lane_graph.Occupancy`,
                the traffic's table of this step): a waiting walker steps out when nothing on the
                lanes it crosses would have to brake hard for it.
            ego: the ego's state.
            dt: the step, s.
        """
        self._t += 1
        walks = self.walks
        for w in self.walkers:
            if w.mode == "stand":
                continue
            lid, near, far, length = walks.lines[w.line]
            if w.mode == "walk":
                w.s += w.dir * w.v * dt
                end = length - CROSSWALK_SETBACK
                if w.dir > 0 and w.s >= end:
                    w.s = end
                    if far is not None and float(self.rng.random()) < CROSS_PROBABILITY:
                        w.mode, w.wait = "wait", 0.0
                        w.target = far if w.lat == near else near
                    else:
                        w.dir = -1.0
                elif w.dir < 0 and w.s <= 1.0:
                    w.s, w.dir = 1.0, 1.0
            elif w.mode == "wait":
                w.wait += dt
                if self._clear(occupancy, ego, w.line):
                    w.mode = "cross"
                elif w.wait > MAX_WAIT:
                    w.mode, w.dir = "walk", -1.0
            else:
                step = w.v * dt
                if abs(w.target - w.lat) <= step:
                    w.lat, w.mode, w.dir = w.target, "walk", -1.0
                else:
                    lat = w.lat + math.copysign(step, w.target - w.lat)
                    if self._free(vehicles, ego, w, lid, lat):
                        w.lat, w.wait = lat, 0.0
                    else:  # something stands on the crosswalk: wait, and after a while go back
                        w.wait += dt
                        if w.wait > BLOCKED_TURN:
                            w.target, w.wait = (near if w.target != near else far), 0.0
            self._pose(w)
        if self._t % 10 == 0:
            self.walkers = [w for w in self.walkers if w.mode in ("cross", "stand")
                            or math.hypot(w.x - ego.x, w.y - ego.y) <= DESPAWN_RADIUS]
            self._spawn(ego, SPAWN_INNER)

    def _free(self, vehicles: Sequence[RoadUser], ego: EgoState, w: Walker, lid, lat: float) -> bool:
        """Whether a walker at ``lat`` on its crosswalk keeps ``WALKER_GAP`` from the ego and the vehicles."""
        x, y, _ = lane_pose(self.roads.geom[lid], w.s, lat)
        for u in (ego, *vehicles):
            dx, dy = x - u.x, y - u.y
            if abs(dx) > 6.0 or abs(dy) > 6.0:
                continue
            c, s = math.cos(u.yaw), math.sin(u.yaw)
            reach = 0.5 * WALKER_SIZE + WALKER_GAP
            if (abs(dx * c + dy * s) < 0.5 * u.length + reach
                    and abs(-dx * s + dy * c) < 0.5 * u.width + reach):
                return False
        return True

    def _pose(self, w: Walker) -> None:
        lid = self.walks.lines[w.line][0]
        x, y, h = lane_pose(self.roads.geom[lid], w.s, w.lat)
        w.x, w.y = x, y
        if w.mode == "cross":
            w.yaw, w.speed = h + math.copysign(0.5 * math.pi, w.target - w.lat), w.v
        else:
            w.yaw, w.speed = (h if w.dir > 0 else h + math.pi), (0.0 if w.mode == "wait" else w.v)

    def _clear(self, occ: Occupancy, ego: EgoState, line: int) -> bool:
        """Whether nothing would have to brake hard for a walker stepping onto this crosswalk."""
        roads = self.roads
        recs = roads.rec
        for lid, s_c in self.walks.crossings[line]:
            for lane, offset in ((lid, 0.0), *((p, roads.length[p]) for p in roads.pred[lid])):
                for rear, front, sp, uid in occ.get(recs[lane], ()):
                    d = s_c + offset - front  # distance of its front to the crosswalk
                    if uid == -1:
                        continue  # the ego is tested below, on its own geometry
                    stop = sp * sp / (2.0 * COMFORT_BRAKING) + CROSS_CLEARANCE
                    if -WALKER_SIZE - (front - rear) < d < stop:
                        return False
        # the ego, on whatever lane: could it reach the crosswalk before it stops?
        lid, near, far, _ = self.walks.lines[line]
        s_c = self.walks.lines[line][3] - CROSSWALK_SETBACK
        g = roads.geom[lid]
        ax, ay, _ = lane_pose(g, s_c, near)
        bx, by, _ = lane_pose(g, s_c, far)
        mx, my = 0.5 * (ax + bx), 0.5 * (ay + by)
        # any heading: an ego turning in a junction points at the crosswalk only at the last moment
        reach = ego.speed * ego.speed / (2.0 * COMFORT_BRAKING) + CROSS_CLEARANCE + 0.5 * ego.length
        return math.hypot(mx - ego.x, my - ego.y) > reach + 0.5 * math.hypot(bx - ax, by - ay)

    def _spawn(self, ego: EgoState, inner: float) -> None:
        block, d2 = self.walks.grid.block_d2(ego.x, ego.y, SPAWN_RADIUS)
        inside = d2 <= SPAWN_RADIUS * SPAWN_RADIUS  # the samples of grid.near(ego, SPAWN_RADIUS)
        target = int(round(self.density * int(np.count_nonzero(inside)) * SAMPLE_STEP / 1000.0))
        have = sum(1 for w in self.walkers if math.hypot(w.x - ego.x, w.y - ego.y) <= SPAWN_RADIUS)
        if inner > 0.0:
            inside &= d2 >= inner * inner
        near = np.flatnonzero(inside)  # rows of block, in grid.near's order
        rng = self.rng
        for _ in range(2 * max(target - have, 0)):
            if have >= target or not len(near):
                break
            x, y, k, s = block[near[int(rng.integers(len(near)))]].tolist()  # Python floats: faster tests
            if math.hypot(x - ego.x, y - ego.y) < 3.0 + ego.length:
                continue
            line = self.walks.lines[int(k)]
            w = Walker(self._next_id, int(k), float(s), line[1], 1.0 if rng.random() < 0.5 else -1.0,
                       WALK_SPEED * float(rng.uniform(0.8, 1.2)), _CLOTHES[int(rng.integers(len(_CLOTHES)))])
            self._pose(w)
            self._next_id += 1
            self.walkers.append(w)
            have += 1

