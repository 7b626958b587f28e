"""OpenDRIVE lanes -> highway-env lanes, a ``RoadNetwork`` and lane connectivity.

Every lane of every lane section becomes a :class:`NetworkLane` (all lane types are kept:
driving, sidewalk, shoulder, parking, median, border, bidirectional, none) keyed by
``(road id, section index, OpenDRIVE lane id)``, with its highway-env lane in the direction of
travel (right lanes, negative ids, along the reference line's s; left lanes against it), its
edges, its road marks and its successors / predecessors.

Lane classes: a lane whose lane section lies on one plan-view record and whose offset and width
are constant there is exactly a highway-env ``StraightLane`` (a ``line``) or ``CircularLane``
(an ``arc`` of at most 90 deg: highway-env's ``CircularLane`` wraps its phase at +-180 deg, the
built-in towns split at 90 deg too); every other lane is a
:class:`~town_gym.towns.opendrive.lanes.SampledLane`.

Connectivity comes from the file's links, never from geometry: lane links between the lane
sections of a road, lane links across road-to-road links (the connecting roads of a junction
link to their incoming and outgoing roads this way) and the lane links of junction connections.
A link to a road, junction or lane that does not exist is an error naming the file and road.

The highway-env graph holds the lanes of :data:`TOWN_LANE_TYPES` (the surface a car may be on
without being off-road). Lane ids are ``(from node, to node, index)``: the nodes are the lane
section boundaries of a road (``"<road>.<boundary>R"`` for the right side, ``"...L"`` for the
left), merged wherever a lane continues into another (the end node of a lane is the start node
of each of its successors), so highway-env's ``graph[to]`` lists a lane's successors; ``index``
numbers the lanes between the same two nodes from the inside out (several single-lane connecting
roads between the same two roads share their nodes).
"""

from __future__ import annotations

from town_gym import quiet_highway_env  # noqa: F401  (before highway-env: the caller's os.environ kept)

# isort: split

import math
from collections import defaultdict
from dataclasses import dataclass

import numpy as np
from highway_env.road.lane import AbstractLane, StraightLane
from highway_env.road.road import RoadNetwork

from town_gym.road.town import LaneId
from town_gym.towns.layouts.geometry import arc_lane
from town_gym.towns.opendrive.geometry import (
    _edges,
    offset_heading,
    offset_points,
    poly_set,
    section_samples,
)
from town_gym.towns.opendrive.lanes import SampledLane
from town_gym.towns.opendrive.parser import OpenDrive, OpenDriveError, Road, RoadMark

LaneKey = tuple[str, int, int]  # (road id, lane-section index, OpenDRIVE lane id)

TOWN_LANE_TYPES: tuple[str, ...] = ("driving", "bidirectional", "parking")
"""Lane types that go into the highway-env graph (and so into a ``Town``'s lane index)."""

MIN_SECTION = 1e-6  # metres: shorter lane sections hold no lanes; links are bridged across them
_ANALYTIC_TOL = 1e-9  # metres: offset / width variation below which a lane is exactly a line or arc
_MAX_ARC = math.pi / 2  # radians: longest CircularLane (see the module docstring)


@dataclass(frozen=True, eq=False)  # arrays inside: identity equality
class NetworkLane:
    """One OpenDRIVE lane of one lane section.

    Attributes:
        key: ``(road id, section index, lane id)``.
        type: the OpenDRIVE lane type.
        junction: id of the junction of its road (``"-1"`` outside junctions).
        lane: the highway-env lane, in the direction of travel.
        lane_id: its id in :attr:`OpenDriveNetwork.road_network` (None for types outside
            :data:`TOWN_LANE_TYPES`).
        s_ref: ``(N,)`` reference-line s of the samples below, in the direction of travel, metres.
        s_lane: ``(N,)`` the lane's own s (arc length of its centre line) at those samples, metres.
        z: ``(N,)`` road elevation at those samples, metres (OpenDRIVE's elevation profile; no
            superelevation in these files).
        left: ``(N, 2)`` left edge in the direction of travel, metres.
        right: ``(N, 2)`` right edge, metres.
        road_marks: the road marks on its outer edge with their start on the reference line,
            ``((s, RoadMark), ...)`` in increasing s (lane 0 of a section is not a NetworkLane:
            see :attr:`OpenDriveNetwork.centre_marks`).
        successors: lanes it continues into.
        predecessors: lanes that continue into it.
    """

    key: LaneKey
    type: str
    junction: str
    lane: AbstractLane
    lane_id: LaneId | None
    s_ref: np.ndarray
    s_lane: np.ndarray
    z: np.ndarray
    left: np.ndarray
    right: np.ndarray
    road_marks: tuple[tuple[float, RoadMark], ...]
    successors: tuple[LaneKey, ...]
    predecessors: tuple[LaneKey, ...]

    def lane_s(self, s_ref: float) -> float:
        """The lane's s at a reference-line position of its section, metres."""
        if self.s_ref[0] <= self.s_ref[-1]:
            return float(np.interp(s_ref, self.s_ref, self.s_lane))
        return float(np.interp(s_ref, self.s_ref[::-1], self.s_lane[::-1]))

    def height_at(self, s: float) -> float:
        """Road elevation at the lane's own s, metres (constant beyond the ends)."""
        return float(np.interp(s, self.s_lane, self.z))

    def mark_at(self, s_ref: float) -> RoadMark | None:
        """The road mark on the lane's outer edge at a reference-line position (None before the first)."""
        return _mark_at(self.road_marks, s_ref)


def _mark_at(marks: tuple[tuple[float, RoadMark], ...], s_ref: float) -> RoadMark | None:
    cur = None
    for s, m in marks:
        if s <= s_ref + 1e-9:
            cur = m
    return cur


@dataclass(frozen=True, eq=False)  # arrays inside: identity equality
class MarkLine:
    """A road mark record drawn along a lane's outer edge (lane 0: the lane-offset line).

    Attributes:
        key: the lane that owns the mark.
        mark: the OpenDRIVE road mark.
        points: ``(N, 2)`` the marked line in the direction of increasing reference s, metres.
        junction: id of the junction of its road (``"-1"`` outside junctions).
    """

    key: LaneKey
    mark: RoadMark
    points: np.ndarray
    junction: str


@dataclass(frozen=True, eq=False)
class OpenDriveNetwork:
    """All lanes of an OpenDRIVE file, their connectivity and the highway-env graph.

    Attributes:
        source: the file name.
        lanes: every lane by key.
        marks: every road mark other than ``none``.
        centre_marks: ``{(road id, section index): ((s, RoadMark), ...)}``, the marks of each
            section's centre lane (on the lane-offset line).
        road_network: highway-env graph of the :data:`TOWN_LANE_TYPES` lanes.
        keys: ``{lane_id: key}`` for the lanes in the graph.
        degenerate_sections: ``(road id, section index)`` of the lane sections shorter than
            :data:`MIN_SECTION`, which hold no lanes (links are bridged across them).
        n_roads: road count.
        n_junctions: junction count.
    """

    source: str
    lanes: dict[LaneKey, NetworkLane]
    marks: tuple[MarkLine, ...]
    centre_marks: dict[tuple[str, int], tuple[tuple[float, RoadMark], ...]]
    road_network: RoadNetwork
    keys: dict[LaneId, LaneKey]
    degenerate_sections: frozenset[tuple[str, int]]
    n_roads: int
    n_junctions: int

    def lane_of(self, road: str, section: int, lane: int) -> NetworkLane:
        """The lane of an OpenDRIVE ``(road id, section index, lane id)``; ``KeyError`` naming it."""
        try:
            return self.lanes[(str(road), int(section), int(lane))]
        except KeyError:
            raise KeyError(f"{self.source}: no lane {lane} in section {section} of road {road}") from None

    def inner_mark_at(self, key: LaneKey, s_ref: float) -> RoadMark | None:
        """The road mark on a lane's inner edge (its inner neighbour's outer mark, or the centre lane's)."""
        rid, k, lane = key
        inner = lane + 1 if lane < 0 else lane - 1
        if inner == 0:
            return _mark_at(self.centre_marks.get((rid, k), ()), s_ref)
        return self.lanes[(rid, k, inner)].mark_at(s_ref)


# --------------------------------------------------------------------------------------------
# Connectivity


def _travels_along_s(lane_id: int) -> bool:
    return lane_id < 0


def _port_is_exit(lane_id: int, end: str) -> bool:
    return (end == "end") == _travels_along_s(lane_id)


def _road_end_section(road: Road, end: str) -> int:
    return 0 if end == "start" else len(road.sections) - 1


def _lane_ids(road: Road, k: int) -> set[int]:
    sec = road.sections[k]
    return {ln.id for ln in sec.left + sec.right}


def _contacts(od: OpenDrive) -> list[tuple[tuple, tuple]]:
    """Pairs of lane ends ``(road, section, lane, "start"|"end")`` that touch, from the links."""
    src = od.source
    out: list[tuple[tuple, tuple]] = []

    def check(rid: str, where: str, road: Road, k: int, lane: int) -> None:
        if lane not in _lane_ids(road, k):
            raise OpenDriveError(
                f"{src}: road {rid}: {where} links to lane {lane} of road {road.id} section {k}, "
                f"which does not exist"
            )

    for rid, road in od.roads.items():
        n = len(road.sections)
        for k in range(n - 1):
            for ln in road.sections[k].left + road.sections[k].right:
                if ln.successor is not None:
                    check(rid, f"lane {ln.id} of section {k}", road, k + 1, ln.successor)
                    out.append(((rid, k, ln.id, "end"), (rid, k + 1, ln.successor, "start")))
            for ln in road.sections[k + 1].left + road.sections[k + 1].right:
                if ln.predecessor is not None:
                    check(rid, f"lane {ln.id} of section {k + 1}", road, k, ln.predecessor)
                    out.append(((rid, k + 1, ln.id, "start"), (rid, k, ln.predecessor, "end")))
        for link, end in ((road.predecessor, "start"), (road.successor, "end")):
            if link is None:
                continue
            if link.element_type == "junction":
                if link.element_id not in od.junctions:
                    raise OpenDriveError(
                        f"{src}: road {rid}: links to junction {link.element_id}, which does not exist"
                    )
                continue
            other = od.roads.get(link.element_id)
            if other is None:
                raise OpenDriveError(
                    f"{src}: road {rid}: links to road {link.element_id}, which does not exist"
                )
            k = _road_end_section(road, end)
            ko = _road_end_section(other, link.contact_point)
            for ln in road.sections[k].left + road.sections[k].right:
                target = ln.predecessor if end == "start" else ln.successor
                if target is None:
                    continue
                check(rid, f"lane {ln.id} at its {end}", other, ko, target)
                out.append(((rid, k, ln.id, end), (other.id, ko, target, link.contact_point)))
    for jid, junction in od.junctions.items():
        for c in junction.connections:
            inc, con = od.roads.get(c.incoming_road), od.roads.get(c.connecting_road)
            if inc is None or con is None:
                missing = c.incoming_road if inc is None else c.connecting_road
                raise OpenDriveError(
                    f"{src}: junction {jid}: connection {c.id} names road {missing}, which does not exist"
                )
            inc_end = _incoming_end(od, jid, inc, con, c.contact_point)
            k_in = _road_end_section(inc, inc_end)
            k_con = _road_end_section(con, c.contact_point)
            for a, b in c.lane_links:
                check(inc.id, f"junction {jid} connection {c.id}", inc, k_in, a)
                check(inc.id, f"junction {jid} connection {c.id}", con, k_con, b)
                out.append(((inc.id, k_in, a, inc_end), (con.id, k_con, b, c.contact_point)))
    return out


def _incoming_end(od: OpenDrive, jid: str, inc: Road, con: Road, con_end: str) -> str:
    """Which end of an incoming road a junction's connecting road touches."""
    link = con.predecessor if con_end == "start" else con.successor
    if link is not None and link.element_type == "road" and link.element_id == inc.id:
        return link.contact_point
    ends = [e for lk, e in ((inc.predecessor, "start"), (inc.successor, "end"))
            if lk is not None and lk.element_type == "junction" and lk.element_id == jid]
    if len(ends) != 1:
        raise OpenDriveError(
            f"{od.source}: road {inc.id}: cannot tell which of its ends junction {jid} connects to "
            f"road {con.id}"
        )
    return ends[0]


def _bridge(edges: set, degenerate: set) -> set:
    """Remove the lanes of degenerate sections, joining each predecessor to each successor."""
    edges = set(edges)
    for z in sorted(degenerate, key=_key_order):
        ins = [a for a, b in edges if b == z and a != z]
        outs = [b for a, b in edges if a == z and b != z]
        edges = {e for e in edges if z not in e}
        edges.update((a, b) for a in ins for b in outs)
    return edges


def missing_topology_edges(net: OpenDriveNetwork, topology) -> tuple[set, set]:
    """CARLA's lane topology against the network's successor links (the reference check).

    Args:
        net: the converted network.
        topology: ``carla.Map.get_topology()``: (entry waypoint, exit waypoint) pairs.

    Returns:
        CARLA's edges as lane keys (sections shorter than a micrometre, which hold no lanes here,
        bridged across) and those of them that no successor link of ``net`` carries. CARLA lists
        a lane that ends without successor as its own successor; those are not counted missing.
    """
    ours = {(k, q) for k, nl in net.lanes.items() for q in nl.successors}
    theirs = {
        ((str(a.road_id), a.section_id, a.lane_id), (str(b.road_id), b.section_id, b.lane_id))
        for a, b in topology
    }
    theirs = _bridge(theirs, {k for e in theirs for k in e if k not in net.lanes})
    dead_ends = {(a, b) for a, b in theirs if a == b and not net.lanes[a].successors}
    return theirs, theirs - ours - dead_ends


def _edges_from_contacts(contacts) -> set[tuple[LaneKey, LaneKey]]:
    """Directed ``(lane, successor)`` pairs: a contact joins the exit of one lane to the entry of another."""
    edges: set[tuple[LaneKey, LaneKey]] = set()
    for a, b in contacts:
        for p, q in ((a, b), (b, a)):
            if _port_is_exit(p[2], p[3]) and not _port_is_exit(q[2], q[3]):
                edges.add((p[:3], q[:3]))
    return edges


# --------------------------------------------------------------------------------------------
# Geometry


def _make_lane(road: Road, k: int, lane_id: int, s: np.ndarray, ed: dict) -> tuple:
    """The highway-env lane of one lane and its samples (travel order)."""
    ti, to, dti, dto = ed[lane_id]
    tc, dtc, w = 0.5 * (ti + to), 0.5 * (dti + dto), np.abs(to - ti)
    pts = offset_points(road, s, tc)
    head = offset_heading(road, s, tc, dtc)
    left = offset_points(road, s, np.maximum(ti, to))
    right = offset_points(road, s, np.minimum(ti, to))
    along = _travels_along_s(lane_id)
    if not along:  # travel against s: reverse, turn round, swap edges
        s, pts, head, w = s[::-1], pts[::-1], head[::-1] + math.pi, w[::-1]
        left, right = right[::-1], left[::-1]
    seg = np.hypot(*np.diff(pts, axis=0).T)
    s_lane = np.concatenate([[0.0], np.cumsum(seg)])
    lane = _analytic_lane(road, k, along, s, pts, tc, w)
    if lane is None:
        lane = SampledLane(pts, head, w)
    else:
        s_lane = s_lane * (float(lane.length) / s_lane[-1]) if s_lane[-1] > 0 else s_lane
    return lane, np.ascontiguousarray(s), s_lane, left, right


def _analytic_lane(road: Road, k: int, along: bool, s, pts, tc, w) -> AbstractLane | None:
    """A ``StraightLane`` / ``CircularLane`` if the lane is exactly one, else None."""
    if np.ptp(tc) > _ANALYTIC_TOL or np.ptp(w) > _ANALYTIC_TOL or float(w[0]) <= 0.0:
        return None
    s0, s1 = road.sections[k].s, road.section_end(k)
    if s1 - s0 <= 1e-6:
        return None
    geos = [g for g in road.geometries if g.s < s1 - 1e-9 and g.s + g.length > s0 + 1e-9]
    if len(geos) != 1:
        return None
    g = geos[0]
    width = float(w[0])
    if g.kind == "line":
        return StraightLane(pts[0], pts[-1], width=width, line_types=None)
    kappa = g.curvature
    radius = 1.0 / kappa - float(tc[0])  # signed: positive on the centre's side of the lane
    sweep = abs(kappa) * (s1 - s0)
    if radius * kappa <= 0.0 or sweep > _MAX_ARC:
        return None
    x, y, h = g.x, g.y, g.hdg
    centre = np.array([x - math.sin(h) / kappa, y + math.cos(h) / kappa])
    a0 = math.atan2(pts[0][1] - centre[1], pts[0][0] - centre[0])
    ccw = (kappa > 0) == along
    a1 = a0 + (sweep if ccw else -sweep)
    return arc_lane(centre, abs(radius), a0, a1, width=width)


def build_network(od: OpenDrive) -> OpenDriveNetwork:
    """Convert a parsed file into lanes, marks, connectivity and the highway-env graph.

    Raises:
        OpenDriveError: a broken link (a road, junction or lane that does not exist), naming
            the file and road.
    """
    degenerate = {
        (rid, k, ln.id)
        for rid, road in od.roads.items()
        for k, sec in enumerate(road.sections)
        if road.section_end(k) - sec.s <= MIN_SECTION
        for ln in sec.left + sec.right
    }
    edges = _bridge(_edges_from_contacts(_contacts(od)), degenerate)
    succ: dict[LaneKey, list[LaneKey]] = defaultdict(list)
    pred: dict[LaneKey, list[LaneKey]] = defaultdict(list)
    for a, b in sorted(edges, key=_edge_order):
        succ[a].append(b)
        pred[b].append(a)
    types = {
        (rid, k, ln.id): ln.type
        for rid, road in od.roads.items()
        for k, sec in enumerate(road.sections)
        for ln in sec.left + sec.right
    }
    town_keys = sorted(
        (key for key, t in types.items() if t in TOWN_LANE_TYPES and key not in degenerate), key=_key_order
    )
    nodes = _nodes(town_keys, edges, types)
    net = RoadNetwork()
    lane_ids: dict[LaneKey, LaneId] = {}
    lanes: dict[LaneKey, NetworkLane] = {}
    marks: list[MarkLine] = []
    geo: dict[LaneKey, tuple] = {}
    road_marks: dict[LaneKey, tuple] = {}
    centre_marks: dict[tuple[str, int], tuple] = {}
    for rid, road in od.roads.items():
        for k, sec in enumerate(road.sections):
            if road.section_end(k) - sec.s <= MIN_SECTION:
                continue
            s = section_samples(road, k)
            ed = _edges(road, k, s)
            for ln in sec.left + sec.right:
                geo[(rid, k, ln.id)] = _make_lane(road, k, ln.id, s, ed)
                road_marks[(rid, k, ln.id)] = tuple((sec.s + m.s_offset, m) for m in ln.road_marks)
            centre_marks[(rid, k)] = tuple((sec.s + m.s_offset, m) for m in sec.center.road_marks)
            for ln in sec.lanes():
                marks.extend(_marks(road, k, ln, s, ed))
    for key in town_keys:
        a, b = nodes[key]
        index = len(net.graph.get(a, {}).get(b, []))
        net.add_lane(a, b, geo[key][0])
        lane_ids[key] = (a, b, index)
    for key, (lane, s_ref, s_lane, left, right) in geo.items():
        road = od.roads[key[0]]
        z = poly_set(road.elevation, s_ref)[0]
        lanes[key] = NetworkLane(
            key=key,
            type=types[key],
            junction=road.junction,
            lane=lane,
            lane_id=lane_ids.get(key),
            s_ref=s_ref,
            s_lane=s_lane,
            z=z,
            left=left,
            right=right,
            road_marks=road_marks[key],
            successors=tuple(succ.get(key, ())),
            predecessors=tuple(pred.get(key, ())),
        )
    return OpenDriveNetwork(
        source=od.source,
        lanes=lanes,
        marks=tuple(marks),
        centre_marks=centre_marks,
        road_network=net,
        keys={lid: key for key, lid in lane_ids.items()},
        degenerate_sections=frozenset(key[:2] for key in degenerate),
        n_roads=len(od.roads),
        n_junctions=len(od.junctions),
    )


def _key_order(key: LaneKey) -> tuple:
    rid, k, lane = key
    return (int(rid) if rid.lstrip("-").isdigit() else math.inf, rid, k, lane > 0, abs(lane))


def _edge_order(e: tuple[LaneKey, LaneKey]) -> tuple:
    return (_key_order(e[0]), _key_order(e[1]))


def _nodes(keys: list[LaneKey], edges, types) -> dict[LaneKey, tuple[str, str]]:
    """``{lane: (from node, to node)}``: section-boundary nodes merged along the town-lane edges."""
    parent: dict[str, str] = {}

    def find(n: str) -> str:
        parent.setdefault(n, n)
        while parent[n] != n:
            parent[n] = parent[parent[n]]
            n = parent[n]
        return n

    def ends(key: LaneKey) -> tuple[str, str]:
        rid, k, lane = key
        if _travels_along_s(lane):
            return f"{rid}.{k}R", f"{rid}.{k + 1}R"
        return f"{rid}.{k + 1}L", f"{rid}.{k}L"

    for a, b in sorted(edges, key=_edge_order):
        if types.get(a) in TOWN_LANE_TYPES and types.get(b) in TOWN_LANE_TYPES:
            x, y = find(ends(a)[1]), find(ends(b)[0])
            if x != y:
                # the smaller name represents the set, so names do not depend on merge order
                lo, hi = sorted((x, y), key=_node_order)
                parent[hi] = lo
    return {key: (find(ends(key)[0]), find(ends(key)[1])) for key in keys}


def _node_order(name: str) -> tuple:
    rid, rest = name.split(".", 1)
    return (int(rid) if rid.lstrip("-").isdigit() else math.inf, rid, int(rest[:-1]), rest[-1])


def _marks(road: Road, k: int, ln, s: np.ndarray, ed: dict) -> list[MarkLine]:
    """The road marks of one lane as polylines on its outer edge (lane 0: the centre line)."""
    sec = road.sections[k]
    s0, s1 = sec.s, road.section_end(k)
    t_outer = ed[ln.id][1]
    out = []
    for i, m in enumerate(ln.road_marks):
        if m.type == "none":
            continue
        a = s0 + m.s_offset
        b = s0 + ln.road_marks[i + 1].s_offset if i + 1 < len(ln.road_marks) else s1
        a, b = max(a, s0), min(b, s1)
        if b - a < 1e-3:
            continue
        inside = (s > a) & (s < b)
        ss = np.concatenate([[a], s[inside], [b]])
        tt = np.interp(ss, s, t_outer)
        out.append(MarkLine((road.id, k, ln.id), m, offset_points(road, ss, tt), road.junction))
    return out
