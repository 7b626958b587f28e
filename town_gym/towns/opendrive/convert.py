"""A :class:`town_gym.road.town.Town` from an :class:`~town_gym.towns.opendrive.network.OpenDriveNetwork`.

- **Lanes:** the network's highway-env graph (the :data:`~town_gym.towns.opendrive.network.TOWN_LANE_TYPES`
  lanes: driving, bidirectional, parking), so off-road means "on none of those".
- **Junction lanes:** the graph lanes of junction connecting roads.
- **Surfaces:** every lane of another type becomes a ground polygon of its kind
  (:data:`SURFACE_OF_LANE_TYPE`), painted first; the graph lanes are painted last as ``road`` (or
  ``parking``), so the overlapping connecting roads of a junction never show a sidewalk on the
  carriageway. A ``curb`` road mark becomes a ``curb`` strip of its width.
- **Markings:** road marks by type and colour (:func:`marking_kind`): single white and yellow
  lines, solid or broken, keep both; two yellow lines are ``double_yellow`` or, with one broken,
  ``solid_broken_yellow`` / ``broken_solid_yellow`` on the side OpenDRIVE gives it. A double
  white line is drawn as one ``solid_white`` line and ``broken broken`` as one broken line
  (neither occurs in CARLA's Town01-07).
- **Structures:** the files have no objects; buildings and street-light poles are generated from
  the road layout in the town's style (:mod:`town_gym.towns.opendrive.scenery`). **Ceilings:** none
  (decks are told apart by height in the lane look-up, ``Town.lane_heights``; the camera does
  not draw them overhead).
- **Heights:** ``Town.lane_heights`` holds each graph lane's centre-line height, so the lane
  monitor keeps to the ego's level where decks cross other roads.
"""

from __future__ import annotations

import numpy as np

from town_gym.road.town import TWO_LINE_MARKINGS, Ceiling, Marking, Surface, Town, ccw
from town_gym.towns.opendrive.network import TOWN_LANE_TYPES, OpenDriveNetwork
from town_gym.towns.opendrive.scenery import SceneryStyle, generate_scenery, scenery_seed

SURFACE_OF_LANE_TYPE: dict[str, str] = {
    "sidewalk": "sidewalk",
    "shoulder": "shoulder",
    "border": "curb",
    "median": "median",
    "restricted": "median",
    "biking": "shoulder",
    "stop": "shoulder",
    "parking": "parking",
    "driving": "road",
    "bidirectional": "road",
    "entry": "road",
    "exit": "road",
    "onRamp": "road",
    "offRamp": "road",
}
"""Ground kind of each OpenDRIVE lane type; lanes of type ``none`` (and unknown types) are not painted."""

_PAINT_ORDER = ("median", "shoulder", "sidewalk", "curb", "parking", "road")
_DEFAULT_MARK_WIDTH = 0.15  # metres, where a road mark gives no width
_MIN_WIDTH = 1e-3  # metres: lanes narrower than this everywhere paint nothing
DECK_CLEARANCE = 4.0  # m: a lane this much above a drivable lane is a deck over it (a ceiling there)
DECK_DEPTH = 1.0  # m from a deck's road surface down to its underside
DECK_VERTEX_SPACING = 3.0  # m between a ceiling's vertices along the deck (chord error < 3 cm at 40 m radius)


def marking_kind(mark_type: str, color: str, lane_id: int = 0) -> str | None:
    """The town marking kind of an OpenDRIVE road mark, or None for no painted line (``none``, ``curb``).

    Args:
        mark_type: OpenDRIVE ``roadMark/@type`` (``"solid"``, ``"broken"``, ``"solid broken"``, ...).
        color: OpenDRIVE ``roadMark/@color`` (``"white"``, ``"yellow"``, ``"standard"``, ...).
        lane_id: the lane that carries the mark. OpenDRIVE lists the lines of a two-line mark from
            the inside out, and on the centre lane (0) from left to right; the town kind names the
            left line first, looking along increasing ``s``, so a left lane's (id > 0) are swapped.
    """
    parts = mark_type.split()
    if not parts or len(parts) > 2 or any(p not in ("solid", "broken") for p in parts):
        return None
    colour = "yellow" if color == "yellow" else "white"
    if len(parts) == 1 or colour == "white" or parts == ["broken", "broken"]:
        return ("solid_" if "solid" in parts else "broken_") + colour
    left, right = parts if lane_id <= 0 else parts[::-1]
    return "double_yellow" if left == right else f"{left}_{right}_yellow"


def build_opendrive_town(
    network: OpenDriveNetwork,
    name: str,
    domain_label: int | None = None,
    description: str = "",
    style: SceneryStyle | None = None,
) -> Town:
    """Build the town of a converted OpenDRIVE network.

    Args:
        network: the converted network.
        name: the town's name (``"CarlaTown03"``).
        domain_label: 0 / 1 for the source towns, None for held-out ones.
        description: one line for listings.
        style: the generated buildings and poles (:mod:`town_gym.towns.opendrive.scenery`, seeded by
            ``name``); None: no structures.

    Returns:
        The :class:`~town_gym.road.town.Town` (no routes or ceilings).
    """
    polys: dict[str, list[np.ndarray]] = {k: [] for k in _PAINT_ORDER}
    junction_lanes = []
    for key in sorted(network.lanes, key=_order):
        nl = network.lanes[key]
        kind = SURFACE_OF_LANE_TYPE.get(nl.type)
        if nl.lane_id is not None:
            kind = "parking" if nl.type == "parking" else "road"
            if nl.junction != "-1":
                junction_lanes.append(nl.lane_id)
        if kind is None:
            continue
        if float(np.max(np.hypot(*(nl.left - nl.right).T))) < _MIN_WIDTH:
            continue
        polys[kind].append(np.concatenate([nl.left, nl.right[::-1]]))
    markings = []
    for m in network.marks:
        width = m.mark.width if m.mark.width > 0 else _DEFAULT_MARK_WIDTH
        if m.mark.type == "curb":
            polys["curb"].append(_strip(m.points, 0.5 * width))
            continue
        kind = marking_kind(m.mark.type, m.mark.color, m.key[2])
        if kind is None or len(m.points) < 2:
            continue
        if kind in TWO_LINE_MARKINGS:
            width = 3.0 * width  # two lines of the mark's width and a gap of the same
        markings.append(Marking(kind, m.points, float(width)))
    surfaces = [Surface(kind, p) for kind in _PAINT_ORDER for p in polys[kind]]
    parts = dict(
        name=name,
        domain_label=domain_label,
        network=network.road_network,
        surfaces=surfaces,
        markings=markings,
        structures=() if style is None else generate_scenery(network, style, scenery_seed(name)),
        junction_lanes=junction_lanes,
        description=description,
        lane_heights={nl.lane_id: (nl.s_lane, nl.z) for nl in network.lanes.values() if nl.lane_id},
        successor_links=successor_links(network),
    )
    flat = Town(ceilings=(), **parts)
    return Town(ceilings=deck_ceilings(network, flat), **parts)


def successor_links(network: OpenDriveNetwork) -> dict:
    """Per graph lane, the graph lanes its OpenDRIVE lane links continue into (``Town.successor_links``).

    Every link counts, also where the next lane's centre line starts off this one's end (Town06
    has joins with a 0.5 m lateral jump).
    """
    out = {}
    for nl in network.lanes.values():
        if nl.lane_id is None:
            continue
        nxt = (network.lanes.get(q) for q in nl.successors)
        out[nl.lane_id] = tuple(q.lane_id for q in nxt if q is not None and q.lane_id is not None)
    return out


def deck_ceilings(network: OpenDriveNetwork, town: Town) -> list[Ceiling]:
    """Ceilings where a road (a deck) passes over a drivable lane below it.

    Every lane with a width (any type: the deck's shoulders and sidewalks too) is walked along its
    samples; a sample whose centre lies over a drivable lane of ``town`` more than
    :data:`DECK_CLEARANCE` metres lower is over a road. Per road and lane section, the reference-s
    intervals where any of its lanes is over a road become one ceiling each, across the whole
    deck (from the outer edge of its outermost lane on one side to that of the other side), with
    vertices every :data:`DECK_VERTEX_SPACING` metres (few, long rim edges: the camera's ray
    casting cost grows with them) and its underside :data:`DECK_DEPTH` metres below the deck's
    road surface, measured from the lowest lane under it (the smallest clearance of the interval).
    The camera draws it like a tunnel roof over the lower road (and, being flat, over the deck's
    own road too: see ``docs/opendrive.md``).
    """
    spans: dict[tuple[str, int], list] = {}
    for key in sorted(network.lanes, key=_order):
        nl = network.lanes[key]
        if len(nl.z) < 2 or float(np.max(np.hypot(*(nl.left - nl.right).T))) < _MIN_WIDTH:
            continue
        mid = 0.5 * (nl.left + nl.right)
        for i, (x, y) in enumerate(mid):
            low = min(
                (town.lane_height(lid, s) for lid, s, _ in town.locate(float(x), float(y))), default=np.inf
            )
            if nl.z[i] - low > DECK_CLEARANCE:
                spans.setdefault(key[:2], []).append((float(nl.s_ref[i]), float(nl.z[i] - low)))
    out = []
    for (road, k), hits in spans.items():
        lanes = [nl for key, nl in network.lanes.items() if key[:2] == (road, k) and len(nl.s_ref) >= 2]
        ids = [nl.key[2] for nl in lanes]
        if min(ids) < 0 < max(ids):  # both sides: the outer edges of the outermost lanes
            sides = [
                (min(lanes, key=lambda nl: nl.key[2]), True),
                (max(lanes, key=lambda nl: nl.key[2]), True),
            ]
        else:  # one side: the outermost lane's outer edge and the innermost's inner edge
            sides = [
                (max(lanes, key=lambda nl: abs(nl.key[2])), True),
                (min(lanes, key=lambda nl: abs(nl.key[2])), False),
            ]
        hits.sort()
        ss = np.array([h[0] for h in hits])
        gaps = np.flatnonzero(np.diff(ss) > 2.0 * DECK_VERTEX_SPACING)
        for part in np.split(np.arange(len(ss)), gaps + 1):
            s0, s1 = ss[part[0]] - 0.5, ss[part[-1]] + 0.5
            n = max(2, int(np.ceil((s1 - s0) / DECK_VERTEX_SPACING)) + 1)
            sv = np.linspace(s0, s1, n)
            a = _edge_at(sides[0][0], sv, outer=sides[0][1])
            b = _edge_at(sides[1][0], sv, outer=sides[1][1])
            height = min(h[1] for h in (hits[j] for j in part)) - DECK_DEPTH
            out.append(Ceiling(ccw(np.concatenate([a, b[::-1]])), float(height)))
    return out


def _edge_at(nl, s_ref: np.ndarray, outer: bool) -> np.ndarray:
    """A lane's outer (``right``, right-hand traffic) or inner edge at reference s values, (N, 2)."""
    edge = nl.right if outer else nl.left
    order = np.argsort(nl.s_ref)
    s = np.clip(s_ref, nl.s_ref[order][0], nl.s_ref[order][-1])
    return np.column_stack(
        [np.interp(s, nl.s_ref[order], edge[order, 0]), np.interp(s, nl.s_ref[order], edge[order, 1])]
    )


def _order(key) -> tuple:
    rid, k, lane = key
    return (int(rid) if rid.lstrip("-").isdigit() else 1 << 30, rid, k, lane)


def _strip(points: np.ndarray, half: float) -> np.ndarray:
    """A polygon of half width ``half`` around a polyline (normals at each vertex), metres."""
    d = np.gradient(points, axis=0)
    n = np.column_stack([-d[:, 1], d[:, 0]])
    n /= np.maximum(np.hypot(n[:, 0], n[:, 1]), 1e-12)[:, None]
    return np.concatenate([points + half * n, (points - half * n)[::-1]])


__all__ = [
    "SURFACE_OF_LANE_TYPE", "TOWN_LANE_TYPES", "build_opendrive_town", "marking_kind", "successor_links",
]
