"""Route commands: the next high-level command of a route at each step, as CARLA's ``RoadOption``.

CARLA's global route planner labels every stretch of a route with a ``RoadOption``: ``LANEFOLLOW``
on roads, and ``LEFT``, ``RIGHT`` or ``STRAIGHT`` through a junction, from the turn angle between
the junction's entry and exit (its ``_compute_connection``, threshold 35 deg). Route-conditioned
agents (CIL, LBC, the leaderboard's agents) read the option of the route ahead. Here the command
is derived from the route's lane sequence and the town's junction lanes (``Town.junction_lanes``:
connectors and roundabout rings):

- a **junction** of a route is a maximal run of consecutive junction lanes in ``route.lanes``
  (a roundabout passage, entry connector, ring pieces and exit connector, is one junction);
- its **turn** is the heading change through it, the unwrapped heading at the end of its last lane
  minus the heading at the start of its first (degrees, counter-clockwise positive), integrated
  over the lanes' geometry every :data:`HEADING_SAMPLE` m;
- its **command** is ``"straight"`` when ``|turn| <`` :data:`STRAIGHT_MAX_DEG` (35 deg, CARLA's
  threshold), else ``"left"`` for a positive and ``"right"`` for a negative turn (a U-turn of
  +180 deg is a left);
- at arc length ``progress`` along the route, the **command** is that of the next junction
  (the one the car is in, or the first ahead) when its entry is at most
  :data:`COMMAND_LOOKAHEAD` (30 m) ahead, otherwise ``"follow_lane"`` (also after the last
  junction); the **distance** is the arc length to the next junction's entry (0 inside a
  junction), or to the goal after the last junction, m.

Curves, ramps and slip roads outside junctions are ``"follow_lane"``, as in CARLA. The routes
never change lanes, so CARLA's lane-change options do not occur.

The observation (``EnvConfig.route_commands``,
:class:`town_gym.views.command_observation.CommandObservation`) is a float32 vector
of :data:`COMMAND_FIELDS`: the command one-hot in :data:`COMMANDS` order, then the distance (m,
clipped to ``[0, MAX_COMMAND_DISTANCE]``). It reads the route and the car's progress along it,
as CARLA's route planner tracks the car along its route; the reference path's shape stays hidden.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from town_gym.angles import wrap_angle

if TYPE_CHECKING:  # pragma: no cover
    import gymnasium as gym

    from town_gym.road.town import Route, Town

COMMANDS: tuple[str, ...] = ("follow_lane", "left", "right", "straight")
"""Command names, in the order of the observation's one-hot entries."""
FOLLOW_LANE, LEFT, RIGHT, STRAIGHT = range(4)
STRAIGHT_MAX_DEG = 35.0
"""Degrees: a junction turning by less than this (either way) is ``"straight"`` (CARLA's threshold)."""
COMMAND_LOOKAHEAD = 30.0
"""Metres: the command switches from ``"follow_lane"`` to the junction's this far before its entry."""
HEADING_SAMPLE = 0.5
"""Metres between the heading samples that integrate a junction's turn."""
MAX_COMMAND_DISTANCE = 1000.0
"""Metres: the observation's distance entry is clipped to this."""
COMMAND_FIELDS: tuple[tuple[str, float, float, str], ...] = (
    *((f"command_{c}", 0.0, 1.0, f"1 when the command is {c!r}") for c in COMMANDS),
    ("command_distance", 0.0, MAX_COMMAND_DISTANCE,
     "arc length to the next junction's entry (0 inside one; to the goal after the last), m"),
)
"""The command observation's fields: ``(name, low, high, meaning)``, in vector order."""
COMMAND_KEY = "command"
"""Key of the command vector in dict observations."""


def classify_turn(turn_deg: float) -> int:
    """The command index of a junction turning by ``turn_deg`` degrees (counter-clockwise positive)."""
    if abs(turn_deg) < STRAIGHT_MAX_DEG:
        return STRAIGHT
    return LEFT if turn_deg > 0.0 else RIGHT


@dataclass(frozen=True)
class Junction:
    """One junction passage of a route.

    Attributes:
        first: index in ``route.lanes`` of its first junction lane.
        last: index in ``route.lanes`` of its last junction lane.
        entry: arc length of its entry along the route's reference path, m (0 when the route
            starts inside it).
        exit: arc length of its exit, m (the route's length when the goal lies inside it).
        turn_deg: heading change through it, degrees, counter-clockwise positive.
        command: index into :data:`COMMANDS` (``left``, ``right`` or ``straight``).
    """

    first: int
    last: int
    entry: float
    exit: float
    turn_deg: float
    command: int


def _lane_turn(lane: Any) -> float:
    """Heading change along one lane from its start to its end, rad (unwrapped)."""
    n = max(2, int(math.ceil(float(lane.length) / HEADING_SAMPLE)) + 1)
    h = np.unwrap([float(lane.heading_at(float(s))) for s in np.linspace(0.0, float(lane.length), n)])
    return float(h[-1] - h[0])


def route_junctions(town: Town, route: Route) -> tuple[Junction, ...]:
    """The junctions a route passes through, in driving order (see the module docstring)."""
    lanes = route.lanes
    owner = np.asarray(route.lane_of_point)
    s = np.asarray(route.s)
    # arc length where lane k begins: the last point of lane k - 1 (the path drops the duplicate)
    last_point = np.searchsorted(owner, np.arange(len(lanes)), side="right") - 1
    out = []
    k = 0
    while k < len(lanes):
        if lanes[k] not in town.junction_lanes:
            k += 1
            continue
        j = k
        while j + 1 < len(lanes) and lanes[j + 1] in town.junction_lanes:
            j += 1
        turn = 0.0
        for m in range(k, j + 1):
            lane = town.lane(lanes[m])
            turn += _lane_turn(lane)
            if m < j:  # the small heading step where two lanes meet (at most 5 deg by the loader)
                nxt = town.lane(lanes[m + 1])
                turn += wrap_angle(float(nxt.heading_at(0.0)) - float(lane.heading_at(float(lane.length))))
        turn_deg = math.degrees(turn)
        entry = float(s[last_point[k - 1]]) if k > 0 else 0.0
        out.append(Junction(k, j, entry, float(s[last_point[j]]), turn_deg, classify_turn(turn_deg)))
        k = j + 1
    return tuple(out)


class RouteCommands:
    """The command and the distance to the next junction along one route.

    Args:
        town: the route's town.
        route: the route.
    """

    def __init__(self, town: Town, route: Route) -> None:
        self.route = route
        self.junctions = route_junctions(town, route)
        self._exits = [j.exit for j in self.junctions]
        self.length = route.length

    def at(self, progress: float) -> tuple[int, float]:
        """``(command index, distance m)`` at arc length ``progress`` along the route."""
        k = bisect.bisect_right(self._exits, progress)
        if k == len(self.junctions):
            return FOLLOW_LANE, max(0.0, self.length - progress)
        junction = self.junctions[k]
        distance = max(0.0, junction.entry - progress)
        return (junction.command if distance <= COMMAND_LOOKAHEAD else FOLLOW_LANE), distance

    def vector(self, progress: float) -> np.ndarray:
        """The observation vector of :data:`COMMAND_FIELDS` at ``progress`` (float32)."""
        command, distance = self.at(progress)
        out = np.zeros(len(COMMAND_FIELDS), dtype=np.float32)
        out[command] = 1.0
        out[-1] = min(distance, MAX_COMMAND_DISTANCE)
        return out


def command_space() -> gym.spaces.Box:
    """The ``Box`` of the command vector (bounds of :data:`COMMAND_FIELDS`)."""
    import gymnasium as gym

    return gym.spaces.Box(np.array([f[1] for f in COMMAND_FIELDS], dtype=np.float32),
                          np.array([f[2] for f in COMMAND_FIELDS], dtype=np.float32), dtype=np.float32)
