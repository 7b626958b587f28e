"""Route tables (one data module per town) and their validation.

A table is ``ROUTES = {"R0": {"lanes": [...], "start": (x, y, heading_deg), "goal": (x, y),
"tags": (...)}, ...}`` in ``town_gym/routes/townNN.py``: plain data, lane ids as highway-env
``(from, to, index)`` triples, metres and degrees. :func:`load_routes` validates each entry against
the town and builds its dense reference path; a broken table raises ``ValueError`` naming the town,
the route and what is wrong.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Mapping

import numpy as np

from town_gym.town import LaneId, Route, Town

ROUTE_NAMES: tuple[str, ...] = ("R0", "R1", "R2", "R3", "R4", "R5")
MIN_LENGTH, MAX_LENGTH = 100.0, 250.0  # metres
CONNECT_TOL = 0.1  # metres between the end of one lane and the start of the next
MIN_START_S = 2.0  # metres into the first lane, so the car starts with free space behind
MIN_GOAL_MARGIN = 10.0  # metres between the goal and the end of the last lane (overshoot check)
PATH_SPACING = 0.4  # metres between reference-path points (<= 0.5 m)
_KEYS = ("lanes", "start", "goal", "tags")


def route_table(town_name: str) -> Mapping[str, Mapping]:
    """The raw route table of a town (``town_gym/routes/townNN.py``)."""
    module = importlib.import_module(f"town_gym.routes.{town_name.lower()}")
    return module.ROUTES


def load_routes(town: Town, table: Mapping[str, Mapping] | None = None) -> dict[str, Route]:
    """Validate a town's route table and build its routes.

    Args:
        town: the built town.
        table: a table to use instead of the town's own (tests pass broken ones).

    Returns:
        ``{"R0": Route, ..., "R5": Route}``.

    Raises:
        ValueError: naming the route and the problem (unknown key or lane, lanes that do not
            connect, a start or goal off its lane, a length outside 100-250 m, missing routes).
    """
    table = route_table(town.name) if table is None else table
    missing = [r for r in ROUTE_NAMES if r not in table]
    extra = [r for r in table if r not in ROUTE_NAMES]
    if missing or extra:
        raise ValueError(
            f"{town.name} route table must have exactly {', '.join(ROUTE_NAMES)}; "
            f"missing {missing}, unexpected {extra}"
        )
    return {name: build_route(town, name, table[name]) for name in ROUTE_NAMES}


def build_route(town: Town, name: str, spec: Mapping) -> Route:
    """Validate one table entry and build its :class:`~town_gym.town.Route`."""
    where = f"{town.name} route {name}"
    bad = [k for k in spec if k not in _KEYS]
    if bad or any(k not in spec for k in _KEYS):
        raise ValueError(f"{where}: keys must be {', '.join(_KEYS)}; got {sorted(spec)}")
    lanes: list[LaneId] = []
    for k, lid in enumerate(spec["lanes"]):
        lid = (str(lid[0]), str(lid[1]), int(lid[2]))
        if lid not in town.lane_index.number:
            raise ValueError(f"{where}: lane {k} {lid!r} is not in the {town.name} network")
        lanes.append(lid)
    if not lanes:
        raise ValueError(f"{where}: the lane sequence is empty")
    for k in range(len(lanes) - 1):
        a, b = town.lane(lanes[k]), town.lane(lanes[k + 1])
        end, start = a.position(a.length, 0.0), b.position(0.0, 0.0)
        gap = float(np.hypot(*(end - start)))
        turn = abs(_wrap(b.heading_at(0.0) - a.heading_at(a.length)))
        if gap > CONNECT_TOL or turn > math.radians(5.0):
            raise ValueError(
                f"{where}: lanes do not connect between lane {k} {lanes[k]!r} (ends at "
                f"({end[0]:.2f}, {end[1]:.2f})) and lane {k + 1} {lanes[k + 1]!r} (starts at "
                f"({start[0]:.2f}, {start[1]:.2f})): {gap:.2f} m apart, headings differ by "
                f"{math.degrees(turn):.1f} deg (at most {CONNECT_TOL} m and 5 deg)"
            )
    try:
        sx, sy, sh_deg = (float(v) for v in spec["start"])
        gx, gy = (float(v) for v in spec["goal"])
    except (TypeError, ValueError):
        raise ValueError(f"{where}: start must be (x, y, heading_deg) and goal (x, y)") from None
    first, last = town.lane(lanes[0]), town.lane(lanes[-1])
    s0, lat0 = first.local_coordinates(np.array([sx, sy]))
    if not (MIN_START_S <= s0 <= first.length) or abs(lat0) > first.width_at(s0) / 2:
        raise ValueError(
            f"{where}: start ({sx:.2f}, {sy:.2f}) is not on the first lane {lanes[0]!r} at least "
            f"{MIN_START_S} m after its start (s={s0:.2f} m, lat={lat0:.2f} m)"
        )
    dh = abs(_wrap(math.radians(sh_deg) - first.heading_at(s0)))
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
    pts, heads, owner = [], [], []
    for k, lid in enumerate(lanes):
        lane = town.lane(lid)
        a = s0 if k == 0 else 0.0
        b = s1 if k == len(lanes) - 1 else float(lane.length)
        n = max(2, int(math.ceil((b - a) / PATH_SPACING)) + 1)
        ss = np.linspace(a, b, n)
        p = np.array([lane.position(float(s), 0.0) for s in ss])
        h = np.array([float(lane.heading_at(float(s))) for s in ss])
        if pts:
            p, h = p[1:], h[1:]
        pts.append(p)
        heads.append(h)
        owner.append(np.full(len(p), k, dtype=np.int64))
    path = np.concatenate(pts)
    seg = np.hypot(*np.diff(path, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    heading = np.array([_wrap(v) for v in np.concatenate(heads)])
    length = float(s[-1])
    if not (MIN_LENGTH <= length <= MAX_LENGTH):
        raise ValueError(f"{where}: length {length:.1f} m is outside {MIN_LENGTH:.0f}-{MAX_LENGTH:.0f} m")
    tags = tuple(str(t) for t in spec["tags"])
    if not tags:
        raise ValueError(f"{where}: give at least one tag")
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
        tags=tags,
        lane_of_point=np.concatenate(owner),
    )


def _wrap(a: float) -> float:
    return -((-a + math.pi) % (2.0 * math.pi) - math.pi)
