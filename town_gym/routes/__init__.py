"""The route files (one YAML data file per town) and their validation.

``town_gym/routes/townNN.yaml`` holds a town's six routes R0-R5 as plain data a user can read and
diff (metres and degrees; heading counter-clockwise from east)::

    town: Town05
    routes:
      R0:
        description: Westbound on the avenue over the canal bridge, left at the cross junction ...
        tags: [avenue, bridge, left_turn, cross_junction]
        start: {x: 130.0, y: 1.75, heading_deg: 180.0}
        goal: {x: 48.25, y: -68.5}
        lanes:                     # highway-env (from, to, index) ids, connected end to start
        - [r13<0, r13<1, 0]
        - ...
        waypoints:                 # points of the lanes' centre line every 10 m, start to goal
        - [120.0, 1.75]
        - ...

:func:`load_routes` validates every route against the town and builds its dense reference path
(a :class:`~town_gym.road.town.Route`); anything wrong raises a one-line ``ValueError`` naming the town,
the route and the problem: a missing or unreadable file, unknown keys, an unknown lane, lanes that
do not connect, a start or goal off its lane, a length outside ``MIN_LENGTH``-``MAX_LENGTH``, a
largest heading change below ``MIN_TURN_DEG``, or waypoints that left the centre line.

The rules (``docs/routes.md``): every route needs steering (a junction turn, roundabout passage,
curve or ramp turning the car by at least 45 deg) and no constant action can complete it.

``python -m town_gym.routes [TOWN ...]`` prints the routes; ``--write-waypoints`` rewrites the
files' waypoints from their lanes, start and goal (after editing those).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from town_gym.angles import wrap_angle
from town_gym.road.town import LaneId, Route, Town

ROUTE_NAMES: tuple[str, ...] = ("R0", "R1", "R2", "R3", "R4", "R5")
ROUTE_DIR = Path(__file__).resolve().parent
MIN_LENGTH, MAX_LENGTH = 90.0, 180.0  # metres, start to goal along the lanes
MIN_TURN_DEG = 45.0  # degrees: the largest heading change along a route must reach this
CONNECT_TOL = 0.1  # metres between the end of one lane and the start of the next
CONNECT_TURN_DEG = 5.0  # degrees between the end heading of one lane and the start of the next
MIN_START_S = 2.0  # metres into the first lane, so the car starts with free space behind
MIN_GOAL_MARGIN = 10.0  # metres between the goal and the end of the last lane (overshoot check)
PATH_SPACING = 0.4  # metres between reference-path points (<= 0.5 m)
WAYPOINT_SPACING = 10.0  # metres between the waypoints written to the files
WAYPOINT_MAX_GAP = 15.0  # metres: the largest gap the loader accepts between consecutive waypoints
WAYPOINT_TOL = 0.05  # metres a waypoint may lie off the centre line (the files round to 0.01 m)
_KEYS = ("description", "tags", "start", "goal", "lanes", "waypoints")
_REWRITE = "rewrite the waypoints: python -m town_gym.routes --write-waypoints"


def route_file(town_name: str) -> Path:
    """Path of a town's route file (``town_gym/routes/townNN.yaml``; a real town's ``carla_townNN.yaml``)."""
    stem = town_name.lower()
    if stem.startswith("carla"):
        stem = "carla_" + stem.removeprefix("carla")
    return ROUTE_DIR / f"{stem}.yaml"


def route_table(town_name: str) -> dict[str, dict]:
    """The raw route entries of a town's file: ``{"R0": {...}, ...}``.

    Raises:
        ValueError: when the file is missing, is not YAML, or is not a mapping with ``town`` (the
            town's name) and ``routes``.
    """
    import yaml

    path = route_file(town_name)
    where = f"{town_name} route file {path}"
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ValueError(f"{where} cannot be read ({err.strerror}); reinstall town-gym") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(err, "problem", None) or type(err).__name__
        raise ValueError(f"{where} is not valid YAML{at}: {problem}") from None
    if not isinstance(data, dict) or set(data) != {"town", "routes"} or not isinstance(data["routes"], dict):
        raise ValueError(f"{where} must be a mapping with exactly the keys 'town' and 'routes' (a mapping)")
    if data["town"] != town_name:
        raise ValueError(f"{where} says town: {data['town']!r}, expected {town_name!r}")
    return data["routes"]


def load_routes(town: Town, table: Mapping[str, Mapping] | None = None) -> dict[str, Route]:
    """Validate a town's routes and build them.

    Args:
        town: the built town.
        table: entries to use instead of the town's file (tests pass broken ones).

    Returns:
        ``{"R0": Route, ..., "R5": Route}``.

    Raises:
        ValueError: one line naming the town, the route and the problem (see the module docstring).
    """
    table = route_table(town.name) if table is None else table
    missing = [r for r in ROUTE_NAMES if r not in table]
    extra = [r for r in table if r not in ROUTE_NAMES]
    if missing or extra:
        raise ValueError(
            f"{town.name} routes must be exactly {', '.join(ROUTE_NAMES)}; "
            f"missing {missing}, unexpected {extra}"
        )
    return {name: build_route(town, name, table[name]) for name in ROUTE_NAMES}


def build_route(town: Town, name: str, spec: Mapping[str, Any], check_waypoints: bool = True) -> Route:
    """Validate one route entry and build its :class:`~town_gym.road.town.Route`.

    Args:
        town: the built town.
        name: the route's name.
        spec: the entry (keys ``description``, ``tags``, ``start``, ``goal``, ``lanes``,
            ``waypoints``).
        check_waypoints: compare the waypoints with the built path (``False`` when rewriting them).
    """
    where = f"{town.name} route {name}"
    if not isinstance(spec, Mapping) or set(spec) != set(_KEYS):
        got = sorted(spec) if isinstance(spec, Mapping) else type(spec).__name__
        raise ValueError(f"{where}: keys must be {', '.join(_KEYS)}; got {got}")
    lanes = _lanes(town, where, spec["lanes"])
    try:
        start = spec["start"]
        sx, sy, sh_deg = (float(start[k]) for k in ("x", "y", "heading_deg"))
        gx, gy = (float(spec["goal"][k]) for k in ("x", "y"))
    except (TypeError, ValueError, KeyError):
        raise ValueError(f"{where}: start must be {{x, y, heading_deg}} and goal {{x, y}}, numbers") from None
    first, last = town.lane(lanes[0]), town.lane(lanes[-1])
    s0, lat0 = first.local_coordinates(np.array([sx, sy]))
    if not (MIN_START_S <= s0 <= first.length) or abs(lat0) > first.width_at(s0) / 2:
        raise ValueError(
            f"{where}: start ({sx:.2f}, {sy:.2f}) is not on the first lane {lanes[0]!r} at least "
            f"{MIN_START_S} m after its start (s={s0:.2f} m, lat={lat0:.2f} m)"
        )
    dh = abs(wrap_angle(math.radians(sh_deg) - first.heading_at(s0)))
    if dh > math.radians(15):
        raise ValueError(
            f"{where}: start heading {sh_deg:.1f} deg is {math.degrees(dh):.1f} deg off the lane "
            f"direction (at most 15 deg)"
        )
    s1, lat1 = last.local_coordinates(np.array([gx, gy]))
    if not (0.0 <= s1 <= last.length - MIN_GOAL_MARGIN) or abs(lat1) > last.width_at(s1) / 2:
        raise ValueError(
            f"{where}: goal ({gx:.2f}, {gy:.2f}) is not on the last lane {lanes[-1]!r} at least "
            f"{MIN_GOAL_MARGIN} m before its end (s={s1:.2f} m of {last.length:.2f}, lat={lat1:.2f})"
        )
    if len(lanes) == 1 and s1 <= s0:
        raise ValueError(f"{where}: goal lies behind the start on the single lane")
    path, s, heading, owner = _centre_line(town, lanes, s0, s1)
    length = float(s[-1])
    if not (MIN_LENGTH <= length <= MAX_LENGTH):
        raise ValueError(f"{where}: length {length:.1f} m is outside {MIN_LENGTH:.0f}-{MAX_LENGTH:.0f} m")
    turn = _turn_deg(heading)
    if turn < MIN_TURN_DEG:
        raise ValueError(
            f"{where}: largest heading change {turn:.1f} deg is below {MIN_TURN_DEG:.0f} deg (every route "
            f"needs a junction turn, roundabout passage, curve or ramp)"
        )
    tags = spec["tags"]
    if not isinstance(tags, (list, tuple)) or not tags or not all(isinstance(t, str) and t for t in tags):
        raise ValueError(f"{where}: tags must be a non-empty list of names")
    description = spec["description"]
    if not isinstance(description, str) or not description.strip() or "\n" in description.strip():
        raise ValueError(f"{where}: description must be one line of text")
    if check_waypoints:
        _check_waypoints(where, spec["waypoints"], path, s)
    for arr in (path, s, heading):
        arr.setflags(write=False)
    return Route(
        name=name,
        town=town.name,
        lanes=tuple(lanes),
        start=(sx, sy, math.radians(sh_deg)),
        goal=(gx, gy),
        path=path,
        s=s,
        heading=heading,
        tags=tuple(tags),
        lane_of_point=owner,
        description=description.strip(),
    )


def route_turn_deg(route: Route) -> float:
    """The largest heading change along a route, degrees (the range of its unwrapped heading)."""
    return _turn_deg(route.heading)


def waypoints(route: Route, spacing: float = WAYPOINT_SPACING) -> list[list[float]]:
    """Points of the route's centre line every ``spacing`` metres after the start, before the goal.

    Rounded to 0.01 m, as the files store them.
    """
    ss = np.arange(spacing, route.length - 0.5 * spacing, spacing)
    xs = np.interp(ss, route.s, route.path[:, 0])
    ys = np.interp(ss, route.s, route.path[:, 1])
    return [[round(float(x), 2), round(float(y), 2)] for x, y in zip(xs, ys, strict=True)]


def route_entry(route: Route) -> dict[str, Any]:
    """The file entry of a built route (its waypoints recomputed), in the files' key order."""
    x, y, h = route.start
    return {
        "description": route.description,
        "tags": list(route.tags),
        "start": {"x": round(x, 2), "y": round(y, 2), "heading_deg": round(math.degrees(h), 2)},
        "goal": {"x": round(route.goal[0], 2), "y": round(route.goal[1], 2)},
        "lanes": [[a, b, i] for a, b, i in route.lanes],
        "waypoints": waypoints(route),
    }


def format_route_file(town: Town, routes: Mapping[str, Route]) -> str:
    """The YAML text of a town's route file (a header comment, then the data)."""
    import yaml

    role = "source" if town.domain_label is not None else "held-out"
    header = (
        f"# {town.name} ({role} town): routes R0-R5, read and checked against the town by\n"
        "# town_gym.routes.load_routes (rules: docs/routes.md). Metres and degrees, heading\n"
        "# counter-clockwise from east. lanes: highway-env (from, to, index) ids, each starting\n"
        f"# where the previous one ends. waypoints: the lanes' centre line every "
        f"{WAYPOINT_SPACING:.0f} m from\n"
        "# start to goal, for reading; after editing lanes, start or goal, refresh them with\n"
        f"#   python -m town_gym.routes --write-waypoints {town.name}\n"
    )
    data = {"town": town.name, "routes": {n: route_entry(r) for n, r in routes.items()}}
    return header + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=1000)


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


def _lanes(town: Town, where: str, raw: Any) -> list[LaneId]:
    """The lane ids of an entry, each in the network and connected to the next."""
    if not isinstance(raw, (list, tuple)) or not raw:
        raise ValueError(f"{where}: lanes must be a non-empty list of [from, to, index] ids")
    lanes: list[LaneId] = []
    for k, lid in enumerate(raw):
        try:
            a, b, i = lid
            lid = (str(a), str(b), int(i))
        except (TypeError, ValueError):
            raise ValueError(f"{where}: lane {k} {lid!r} is not a [from, to, index] id") from None
        if lid not in town.lane_index.number:
            raise ValueError(f"{where}: lane {k} {lid!r} is not in the {town.name} network")
        lanes.append(lid)
    for k in range(len(lanes) - 1):
        if not lanes_link(town, lanes[k], lanes[k + 1]):
            a, b = town.lane(lanes[k]), town.lane(lanes[k + 1])
            end, start = a.position(a.length, 0.0), b.position(0.0, 0.0)
            gap, turn = _link_gap(town, lanes[k], lanes[k + 1])
            raise ValueError(
                f"{where}: lanes do not connect between lane {k} {lanes[k]!r} (ends at "
                f"({end[0]:.2f}, {end[1]:.2f})) and lane {k + 1} {lanes[k + 1]!r} (starts at "
                f"({start[0]:.2f}, {start[1]:.2f})): {gap:.2f} m apart, headings differ by "
                f"{math.degrees(turn):.1f} deg (at most {CONNECT_TOL} m and {CONNECT_TURN_DEG:g} deg, "
                "at one node)"
            )
    return lanes


def _link_gap(town: Town, a: LaneId, b: LaneId) -> tuple[float, float]:
    """Gap (m) and heading step (rad, unsigned) from the end of lane ``a`` to the start of lane ``b``."""
    la, lb = town.lane(a), town.lane(b)
    gap = float(np.hypot(*(la.position(la.length, 0.0) - lb.position(0.0, 0.0))))
    return gap, abs(wrap_angle(lb.heading_at(0.0) - la.heading_at(la.length)))


def lanes_link(town: Town, a: LaneId, b: LaneId) -> bool:
    """Whether a route may drive from lane ``a`` into lane ``b``: the loader's rule.

    They must meet at one graph node, at most ``CONNECT_TOL`` m and ``CONNECT_TURN_DEG`` apart.
    """
    if a[1] != b[0]:
        return False
    gap, turn = _link_gap(town, a, b)
    return gap <= CONNECT_TOL and turn <= math.radians(CONNECT_TURN_DEG)


def _centre_line(
    town: Town, lanes: list[LaneId], s0: float, s1: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Dense centre line from ``s0`` on the first lane to ``s1`` on the last: points, s, heading, lane."""
    pts, heads, owner = [], [], []
    for k, lid in enumerate(lanes):
        lane = town.lane(lid)
        a = s0 if k == 0 else 0.0
        b = s1 if k == len(lanes) - 1 else float(lane.length)
        n = max(2, int(math.ceil((b - a) / PATH_SPACING)) + 1)
        ss = np.linspace(a, b, n)
        p = np.array([lane.position(float(v), 0.0) for v in ss])
        h = np.array([float(lane.heading_at(float(v))) for v in ss])
        if pts:
            p, h = p[1:], h[1:]
        pts.append(p)
        heads.append(h)
        owner.append(np.full(len(p), k, dtype=np.int64))
    path = np.concatenate(pts)
    seg = np.hypot(*np.diff(path, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    heading = np.array([wrap_angle(v) for v in np.concatenate(heads)])
    return path, s, heading, np.concatenate(owner)


def _check_waypoints(where: str, raw: Any, path: np.ndarray, s: np.ndarray) -> None:
    """Waypoints lie on the centre line, in order, at most ``WAYPOINT_MAX_GAP`` apart (with the ends)."""
    try:
        pts = np.array(raw, dtype=float).reshape(-1, 2)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: waypoints must be a list of [x, y] points") from None
    if len(pts) != (len(raw) if isinstance(raw, (list, tuple)) else -1):
        raise ValueError(f"{where}: waypoints must be a list of [x, y] points")
    at = []
    for k, p in enumerate(pts):
        j = int(np.argmin(np.hypot(*(path - p).T)))
        seg = _point_segment_distance(path, j, p)
        if seg > WAYPOINT_TOL:
            raise ValueError(
                f"{where}: waypoint {k} ({p[0]:.2f}, {p[1]:.2f}) is {seg:.2f} m off the lanes' centre line "
                f"(at most {WAYPOINT_TOL} m); {_REWRITE}"
            )
        at.append(float(s[j]))
    marks = np.array([0.0, *at, float(s[-1])])
    gaps = np.diff(marks)
    if np.any(gaps <= 0.0):
        raise ValueError(f"{where}: waypoints must follow the route from start to goal in order")
    if gaps.max() > WAYPOINT_MAX_GAP:
        k = int(np.argmax(gaps))
        raise ValueError(
            f"{where}: {gaps[k]:.1f} m between waypoints {k - 1} and {k} (start and goal included) is more "
            f"than {WAYPOINT_MAX_GAP:.0f} m; {_REWRITE}"
        )


def _point_segment_distance(path: np.ndarray, j: int, p: np.ndarray) -> float:
    """Distance from ``p`` to the polyline segments next to vertex ``j``, m."""
    best = math.inf
    for a in (j - 1, j):
        if 0 <= a < len(path) - 1:
            u = path[a + 1] - path[a]
            t = float(np.clip(np.dot(p - path[a], u) / np.dot(u, u), 0.0, 1.0))
            best = min(best, float(np.hypot(*(path[a] + t * u - p))))
    return best


def _turn_deg(heading: np.ndarray) -> float:
    h = np.unwrap(np.asarray(heading, dtype=float))
    return math.degrees(float(h.max() - h.min()))


