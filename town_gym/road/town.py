"""Town data model: lanes (a highway-env ``RoadNetwork``), scenery polygons, routes and a lane index.

Frames (see ``docs/architecture.md``): x east, y north, metres; heading counter-clockwise from +x.
A lane's lateral coordinate is positive to the LEFT of its direction of travel. highway-env's
``StraightLane``, ``SineLane`` and ``PolyLaneFixedWidth`` follow that rule in this y-up frame as they
are. ``CircularLane`` also does, but its ``clockwise`` flag is named for highway-env's y-down drawing:
``clockwise=True`` means the phase *increases* along the lane, which is counter-clockwise (a left
curve) in our y-up frame. The builders in ``town_gym/towns/layouts`` construct every arc through one
helper that takes the turning direction in our frame, so nothing else needs to know.

The lane look-ups (``lanes_at``, ``locate``, ``closest_lane``) go through the town's
:class:`~town_gym.road.lane_index.LaneIndex` (:mod:`town_gym.road.lane_index`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np
from highway_env.road.lane import AbstractLane
from highway_env.road.road import RoadNetwork

from town_gym.road.lane_index import LaneId, LaneIndex

MARKING_KINDS = (
    "broken_white",
    "solid_white",
    "double_yellow",
    "solid_yellow",
    "broken_yellow",
    "solid_broken_yellow",
    "broken_solid_yellow",
    "stop_line",
)
"""Painted line kinds. ``double_yellow``: two solid yellow lines; ``solid_broken_yellow`` /
``broken_solid_yellow``: two yellow lines, the first word the one on the left of the polyline's
direction (you may cross from the broken side)."""
TWO_LINE_MARKINGS = frozenset({"double_yellow", "solid_broken_yellow", "broken_solid_yellow"})
"""Kinds drawn as two lines; their ``Marking.width`` spans both lines and the gap between them."""
LEVEL_TOLERANCE = 2.5  # m: a lane more than this above or below the ego's lane is another level (deck/road)


def polygon_area(poly: np.ndarray) -> float:
    """Signed area of a polygon ``(N, 2)`` (positive for counter-clockwise), square metres."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def ccw(poly: np.ndarray) -> np.ndarray:
    """The polygon ``(N, 2)`` as float64 with counter-clockwise orientation (reversed if clockwise)."""
    p = np.asarray(poly, dtype=np.float64)
    return p if polygon_area(p) >= 0 else p[::-1].copy()


@dataclass(frozen=True, eq=False)  # arrays inside: identity equality
class Marking:
    """A painted line on the road surface.

    Attributes:
        kind: one of ``MARKING_KINDS``.
        points: (N, 2) polyline, metres.
        width: line width in metres (a ``TWO_LINE_MARKINGS`` kind: both lines and the gap, each a third).
    """

    kind: str
    points: np.ndarray
    width: float = 0.15


@dataclass(frozen=True, eq=False)  # arrays inside: identity equality
class Surface:
    """A flat ground polygon; surfaces are painted in list order (later ones on top).

    Attributes:
        kind: ``"road"``, ``"sidewalk"``, ``"curb"``, ``"grass"``, ``"median"``, ``"water"``, ...
        polygon: (N, 2) vertices, metres.
    """

    kind: str
    polygon: np.ndarray


@dataclass(frozen=True, eq=False)  # arrays inside: identity equality
class Structure:
    """A vertical prism: the camera shows it and the car collides with it when ``solid``.

    Attributes:
        kind: ``"building"``, ``"barrier"``, ``"tunnel_wall"``, ``"pole"``, ``"pillar"``, ``"wall"``.
        polygon: (N, 2) footprint, counter-clockwise, metres.
        height: top above ground, metres.
        solid: whether touching it is a collision.
    """

    kind: str
    polygon: np.ndarray
    height: float
    solid: bool = True


@dataclass(frozen=True, eq=False)  # arrays inside: identity equality
class Ceiling:
    """An overhead slab (tunnel roof, overpass deck).

    Attributes:
        polygon: (N, 2) footprint, metres.
        height: height of its underside above the ground, metres.
    """

    polygon: np.ndarray
    height: float


@dataclass(frozen=True, eq=False)  # arrays inside: identity equality
class Route:
    """A fixed driving task: a connected lane sequence with a dense reference path.

    Attributes:
        name: ``"R0"`` ... ``"R5"``.
        town: the town's name.
        lanes: connected lane sequence (highway-env lane indices).
        start: start pose (x, y, heading), metres and radians.
        goal: goal position (x, y), metres.
        path: (N, 2) reference polyline from start to goal, spacing <= 0.5 m.
        s: (N,) arc length along ``path``, metres, ``s[0] == 0``.
        heading: (N,) tangent heading of ``path``, radians.
        lane_of_point: (N,) index into ``lanes`` of the lane each path point lies on.
        tags: feature tags (``"curve"``, ``"left_turn"``, ``"right_turn"``, ``"roundabout"``, ...).
        description: one line saying what the route asks of the driver.
    """

    name: str
    town: str
    lanes: tuple[LaneId, ...]
    start: tuple[float, float, float]
    goal: tuple[float, float]
    path: np.ndarray
    s: np.ndarray
    heading: np.ndarray
    tags: tuple[str, ...]
    lane_of_point: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    description: str = ""

    @property
    def length(self) -> float:
        """Route length from start to goal along the reference path, metres."""
        return float(self.s[-1])


# --------------------------------------------------------------------------------------------
# Town
# --------------------------------------------------------------------------------------------


class Town:
    """A built town: lanes, scenery, junction lanes, routes and the lane index.

    Build one through :func:`town_gym.towns.get_town`; the fields are read-only by convention.

    Attributes:
        name: ``"Town03"`` ... ``"Town06"``.
        domain_label: 0 for Town05, 1 for Town06, ``None`` for the held-out towns.
        bounds: (xmin, ymin, xmax, ymax) of all geometry, metres.
        network: the highway-env road network (lane ids are its ``(from, to, index)`` triples).
        surfaces, markings, structures, ceilings: static scenery.
        routes: ``{"R0": Route, ...}``.
        junction_lanes: lanes inside junctions (connectors, roundabout rings): no lane markings
            there, so no lane-invasion events.
        lane_index: the spatial index.
        lane_heights: per lane, ``(s, z)`` samples of its centre line's height, metres (the real
            towns, whose decks cross other roads); ``None`` for a flat town. See
            :meth:`lanes_near_height`.
        successor_links: per lane, the lanes its source links it to (the real towns: OpenDRIVE's
            lane links, some with a lateral jump at the join); ``None``: :meth:`successors` finds
            them by geometry (the built-in towns).
    """

    def __init__(
        self,
        name: str,
        domain_label: int | None,
        network: RoadNetwork,
        surfaces: Iterable[Surface],
        markings: Iterable[Marking],
        structures: Iterable[Structure],
        ceilings: Iterable[Ceiling],
        junction_lanes: Iterable[LaneId],
        bounds: tuple[float, float, float, float] | None = None,
        description: str = "",
        lane_heights: Mapping[LaneId, tuple[np.ndarray, np.ndarray]] | None = None,
        successor_links: Mapping[LaneId, Iterable[LaneId]] | None = None,
    ) -> None:
        self.name = name
        self.successor_links = None
        if successor_links is not None:
            self.successor_links = {tuple(a): tuple(map(tuple, b)) for a, b in successor_links.items()}
        self.lane_heights = None if lane_heights is None else dict(lane_heights)
        self.domain_label = domain_label
        self.network = network
        self.surfaces = tuple(surfaces)
        self.markings = tuple(markings)
        self.structures = tuple(structures)
        self.ceilings = tuple(ceilings)
        self.junction_lanes = frozenset(junction_lanes)
        self.description = description
        ids, lanes = [], []
        for a, to_dict in network.graph.items():
            for b, lane_list in to_dict.items():
                for i, lane in enumerate(lane_list):
                    ids.append((a, b, i))
                    lanes.append(lane)
        unknown = self.junction_lanes - set(ids)
        if unknown:
            raise ValueError(f"{name}: junction lanes not in the network: {sorted(unknown)[:5]}")
        self.lane_index = LaneIndex(ids, lanes)
        if bounds is None:
            pts = [p.polygon for p in self.surfaces] + [p.polygon for p in self.structures]
            pts += list(self.lane_index.centrelines)
            allp = np.concatenate(pts)
            bounds = (
                float(allp[:, 0].min()),
                float(allp[:, 1].min()),
                float(allp[:, 0].max()),
                float(allp[:, 1].max()),
            )
        self.bounds = bounds
        self.routes: dict[str, Route] = {}

    # ---- lanes -----------------------------------------------------------------------------
    @property
    def lane_ids(self) -> tuple[LaneId, ...]:
        """All lane ids in index order."""
        return self.lane_index.lane_ids

    def lane(self, lane_id: LaneId) -> AbstractLane:
        """The highway-env lane of an id; raises ``KeyError`` naming the id if unknown."""
        try:
            return self.lane_index.lanes[self.lane_index.number[tuple(lane_id)]]
        except KeyError:
            raise KeyError(f"{self.name} has no lane {tuple(lane_id)!r}") from None

    def lanes_at(self, x: float, y: float) -> list[LaneId]:
        """Lanes whose surface contains the point (0 <= s <= length, |lat| <= width / 2).

        A lane's ends reach :data:`~town_gym.road.lane_index.END_TOLERANCE` (1 mm) further, so a point
        at ``s = 0`` of a lane is on it whatever the rounding.
        """
        return self.lane_index.lanes_at(x, y)

    def locate(self, x: float, y: float) -> list[tuple[LaneId, float, float]]:
        """``(lane_id, s, lat)`` for every lane containing the point (see :meth:`LaneIndex.locate`)."""
        return self.lane_index.locate(x, y)

    def lane_height(self, lane_id: LaneId, s: float) -> float:
        """Height of a lane's centre line at ``s``, m (0 in a flat town)."""
        if self.lane_heights is None:
            return 0.0
        ss, zs = self.lane_heights[lane_id]
        return float(np.interp(s, ss, zs))

    def lanes_near_height(
        self, hits: list[tuple[LaneId, float, float]], z: float | None
    ) -> list[tuple[LaneId, float, float]]:
        """The hits of :meth:`locate` whose lane lies at height ``z`` (within ``LEVEL_TOLERANCE``).

        Lanes that cross in plan at different heights (a deck over a road) are told apart this
        way; ``z`` is the height of the ego's lane where it is. A flat town, or ``z`` None (not
        yet known), keeps every hit.
        """
        if self.lane_heights is None or z is None:
            return hits
        return [h for h in hits if abs(self.lane_height(h[0], h[1]) - z) <= LEVEL_TOLERANCE]

    def closest_lane(self, x: float, y: float, heading: float | None = None) -> LaneId:
        """Closest lane, as ``RoadNetwork.get_closest_lane_index`` (see :meth:`LaneIndex.closest_lane`)."""
        return self.lane_index.closest_lane(x, y, heading)

    def lane_coordinates(self, lane_id: LaneId, x: float, y: float) -> tuple[float, float]:
        """(s, lat) of a point w.r.t. one lane, metres; lat positive to the lane's left."""
        return self.lane_index.lane_coordinates(tuple(lane_id), x, y)

    def route_lanes_at(self, route: Route, x: float, y: float) -> list[tuple[int, LaneId, float, float]]:
        """The lanes of a route that contain the point: ``(position in route.lanes, lane_id, s, lat)``.

        An empty list means the point is on none of the route's lanes (it may still be on another
        lane; see :meth:`locate`).
        """
        where = {lid: k for k, lid in enumerate(route.lanes)}
        return [(where[lid], lid, s, lat) for lid, s, lat in self.locate(x, y) if lid in where]

    def successors(self, lane_id: LaneId) -> list[LaneId]:
        """Lanes that continue this one.

        A real town's are the lanes its OpenDRIVE file links it to (``successor_links``), every
        one of them; a built-in town's, the lanes that start at the node where this one ends
        and within 0.1 m of its end.
        """
        a, b, i = lane_id
        end = self.lane(lane_id).position(self.lane(lane_id).length, 0.0)  # KeyError for an unknown id
        if self.successor_links is not None:
            return list(self.successor_links.get(tuple(lane_id), ()))
        out = []
        for c, lane_list in self.network.graph.get(b, {}).items():
            for j, lane in enumerate(lane_list):
                if np.hypot(*(lane.position(0.0, 0.0) - end)) <= 0.1:
                    out.append((b, c, j))
        return out

    def __repr__(self) -> str:
        return (
            f"Town({self.name!r}, lanes={len(self.lane_ids)}, junction_lanes={len(self.junction_lanes)}, "
            f"routes={sorted(self.routes)})"
        )
