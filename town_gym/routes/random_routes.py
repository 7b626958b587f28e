"""Routes between random lanes of a town (``EnvConfig.routes = "random"``).

The six fixed routes R0-R5 of a town are one task each; route-conditioned agents (with
``EnvConfig.route_commands``) want many. :class:`RouteSampler` draws one per reset:

1. a **start**: a lane drawn uniformly from the town's road lanes (not junction lanes, as CARLA's
   spawn points lie on roads) and a point on it at least ``MIN_START_S`` (2 m) after its start,
   heading along the lane;
2. a **goal lane** drawn uniformly from the road lanes a graph search over the lane links
   (Dijkstra on lane length; a link is what the route loader accepts,
   :func:`town_gym.routes.lanes_link`) reaches from the start so that some point of the lane at
   least ``MIN_GOAL_MARGIN`` (10 m) before its end lies ``MIN_LENGTH``-``MAX_LENGTH`` (90-180 m)
   from the start along the shortest lane path, with :data:`LENGTH_MARGIN` to spare;
3. a **goal** point drawn uniformly on that part of the goal lane;
4. the route is built and checked by the route files' own validator
   (:func:`town_gym.routes.build_route`: lanes connected, start and goal on their lanes, length
   90-180 m, a heading change of at least 45 deg); a draw that fails (mostly: too little
   turning) is drawn again, up to :data:`MAX_TRIES` times.

Every draw comes from the generator passed in (the env's seeded ``np_random``), so a reset seed
gives the same route. Sampled routes follow the route rules 1 and 2 of ``docs/routes.md``
(length, steering) by construction, and pass the difficulty bound of rules 3-4 as measured on a
seeded sample (``tests/town_gym/test_random_routes.py``: on 30 sampled routes per built-in town
no constant action of the 147 and no uniformly random policy reaches a goal). They are named
``"random"``.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from town_gym.road.town import LaneId, Route, Town
from town_gym.routes import (
    MAX_LENGTH,
    MIN_GOAL_MARGIN,
    MIN_LENGTH,
    MIN_START_S,
    build_route,
    lanes_link,
)

RANDOM_ROUTE_NAME = "random"
"""The ``Route.name`` (and ``info["route"]``) of a sampled route."""
MAX_TRIES = 200
"""Draws of a start before :meth:`RouteSampler.sample` gives up (the towns need a handful)."""
LENGTH_MARGIN = 1.0
"""Metres kept inside 90-180 m when the goal is drawn: the validator measures the sampled centre
line, whose length differs from the lanes' by a few centimetres."""


class RouteSampler:
    """Draws random routes in one town (see the module docstring).

    Args:
        town: the built town.
    """

    def __init__(self, town: Town) -> None:
        self.town = town
        ids = town.lane_ids
        self.length = {lid: float(town.lane(lid).length) for lid in ids}
        self.links: dict[LaneId, tuple[LaneId, ...]] = {
            lid: tuple(b for b in town.successors(lid) if lanes_link(town, lid, b)) for lid in ids
        }
        road = [lid for lid in ids if lid not in town.junction_lanes]
        self.starts: tuple[LaneId, ...] = tuple(lid for lid in road if self.length[lid] > MIN_START_S)
        self.goals: tuple[LaneId, ...] = tuple(lid for lid in road if self.length[lid] > MIN_GOAL_MARGIN)

    def reach(
        self, start: LaneId, first: float, limit: float = math.inf
    ) -> dict[LaneId, tuple[float, LaneId]]:
        """Lanes reachable from the end of ``start``: ``{lane: (distance to its start m, previous lane)}``.

        Args:
            start: the lane the search leaves from (not in the result unless a loop leads back).
            first: distance from the start point to the end of ``start``, m.
            limit: lanes whose start lies farther than this are not expanded, m.
        """
        out: dict[LaneId, tuple[float, LaneId]] = {}
        heap: list[tuple[float, int, LaneId, LaneId]] = [(first, 0, b, start) for b in self.links[start]]
        heapq.heapify(heap)
        order = 1  # tie-breaker: equal distances pop in push order, never by comparing lane ids
        while heap:
            d, _, lane, prev = heapq.heappop(heap)
            if lane in out or d > limit:
                continue
            out[lane] = (d, prev)
            for b in self.links[lane]:
                if b not in out:
                    heapq.heappush(heap, (d + self.length[lane], order, b, lane))
                    order += 1
        return out

    def lane_path(self, start: LaneId, goal: LaneId) -> list[LaneId] | None:
        """The shortest linked lane sequence from ``start`` to ``goal`` (both included), None if none."""
        if start == goal:
            return [start]
        found = self.reach(start, self.length[start])
        if goal not in found:
            return None
        return self._unwind(found, start, goal)

    @staticmethod
    def _unwind(found: dict[LaneId, tuple[float, LaneId]], start: LaneId, goal: LaneId) -> list[LaneId]:
        path = [goal]
        while path[-1] != start:
            path.append(found[path[-1]][1])
        return path[::-1]

    def sample(self, rng: np.random.Generator) -> Route:
        """A random route (see the module docstring), drawn from ``rng``.

        Raises:
            RuntimeError: no valid route in :data:`MAX_TRIES` draws (a town without one).
        """
        lo_len, hi_len = MIN_LENGTH + LENGTH_MARGIN, MAX_LENGTH - LENGTH_MARGIN
        for _ in range(MAX_TRIES):
            start = self.starts[int(rng.integers(len(self.starts)))]
            s0 = float(rng.uniform(MIN_START_S, self.length[start]))
            found = self.reach(start, self.length[start] - s0, hi_len)
            options = []
            for lane in self.goals:
                if lane == start:
                    d = -s0  # the goal ahead on the start lane itself
                elif lane in found:
                    d = found[lane][0]
                else:
                    continue
                lo, hi = max(0.0, lo_len - d), min(self.length[lane] - MIN_GOAL_MARGIN, hi_len - d)
                if lane == start:
                    lo = max(lo, s0)
                if hi > lo:
                    options.append((lane, lo, hi))
            if not options:
                continue  # a dead end, or no road lane at the right distance
            goal, lo, hi = options[int(rng.integers(len(options)))]
            s1 = float(rng.uniform(lo, hi))
            lanes = [start] if goal == start else self._unwind(found, start, goal)
            route = self._build(lanes, s0, s1)
            if route is not None:
                return route
        raise RuntimeError(f"{self.town.name}: no random route passed the route rules in {MAX_TRIES} draws")

    def _build(self, lanes: list[LaneId], s0: float, s1: float) -> Route | None:
        """The validated route from ``s0`` on the first lane to ``s1`` on the last (None: a rule fails)."""
        first, last = self.town.lane(lanes[0]), self.town.lane(lanes[-1])
        sx, sy = (float(v) for v in first.position(s0, 0.0))
        gx, gy = (float(v) for v in last.position(s1, 0.0))
        spec = {
            "description": f"Random route from lane {list(lanes[0])} to lane {list(lanes[-1])}.",
            "tags": [RANDOM_ROUTE_NAME],
            "start": {"x": sx, "y": sy, "heading_deg": math.degrees(float(first.heading_at(s0)))},
            "goal": {"x": gx, "y": gy},
            "lanes": [list(lid) for lid in lanes],
            "waypoints": [],
        }
        try:
            return build_route(self.town, RANDOM_ROUTE_NAME, spec, check_waypoints=False)
        except ValueError:
            return None  # mostly a route that turns by less than MIN_TURN_DEG
