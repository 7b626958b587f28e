import copy
import importlib.util
import math

import numpy as np
import pytest

from town_gym.routes import MAX_LENGTH, MIN_LENGTH, ROUTE_NAMES, load_routes, route_table
from town_gym.towns import TOWN_NAMES, get_town

BUILT = [n for n in TOWN_NAMES if importlib.util.find_spec(f"town_gym.towns.{n.lower()}") is not None]
SIGNATURE = {
    "Town03": {"roundabout"},
    "Town04": {"slip_road", "figure8"},
    "Town05": {"ring_highway", "cross_junction"},
    "Town06": {"ramp", "michigan_left"},
}


@pytest.fixture(scope="module", params=BUILT)
def town(request):
    return get_town(request.param)


def test_six_routes_with_lengths(town):
    assert tuple(town.routes) == ROUTE_NAMES
    for r in town.routes.values():
        assert r.town == town.name
        assert MIN_LENGTH <= r.length <= MAX_LENGTH


def test_lanes_connect(town):
    for r in town.routes.values():
        for a, b in zip(r.lanes[:-1], r.lanes[1:], strict=True):
            la, lb = town.lane(a), town.lane(b)
            assert np.hypot(*(la.position(la.length, 0) - lb.position(0, 0))) <= 0.1
            assert a[1] == b[0]  # graph-connected too: the next lane starts at this lane's end node


def test_reference_path(town):
    for r in town.routes.values():
        step = np.hypot(*np.diff(r.path, axis=0).T)
        assert step.max() <= 0.5 and step.min() > 1e-6
        assert r.s[0] == 0.0 and np.all(np.diff(r.s) > 0)
        assert np.allclose(np.diff(r.s), step)
        # heading is the tangent of the path
        mid = np.arctan2(np.diff(r.path[:, 1]), np.diff(r.path[:, 0]))
        err = np.angle(np.exp(1j * (mid - r.heading[:-1])))
        assert np.abs(err).max() < 0.1
        assert np.hypot(*(r.path[0] - r.start[:2])) < 0.05
        assert np.hypot(*(r.path[-1] - np.array(r.goal))) < 0.05
        assert len(r.lane_of_point) == len(r.path)
        # drivable: curvature radius >= 8 m everywhere
        dh = np.abs(np.angle(np.exp(1j * np.diff(r.heading))))
        ds = np.diff(r.s)
        assert (dh / ds).max() <= 1 / 8.0 + 1e-3


def test_start_and_goal_on_their_lanes(town):
    for r in town.routes.values():
        first, last = town.lane(r.lanes[0]), town.lane(r.lanes[-1])
        s, lat = first.local_coordinates(np.array(r.start[:2]))
        assert s >= 2.0 and abs(lat) < 0.01
        assert abs(math.remainder(r.start[2] - first.heading_at(s), 2 * math.pi)) < 1e-3
        s, lat = last.local_coordinates(np.array(r.goal))
        assert s <= last.length - 10.0 and abs(lat) < 0.01
        assert r.lanes[0] in town.lanes_at(*r.start[:2])
        assert r.lanes[-1] in town.lanes_at(*r.goal)


def test_tag_coverage(town):
    tags = set().union(*(r.tags for r in town.routes.values()))
    assert {"straight", "curve", "left_turn", "right_turn"} <= tags
    assert SIGNATURE[town.name] & tags, (town.name, tags)
    if town.name == "Town06":
        assert SIGNATURE["Town06"] <= tags


def test_turn_routes_use_junction_lanes(town):
    for r in town.routes.values():
        if "left_turn" in r.tags or "right_turn" in r.tags:
            assert any(lid in town.junction_lanes for lid in r.lanes)


def test_broken_table_names_route_and_break(town):
    table = copy.deepcopy(dict(route_table(town.name)))
    spec = dict(table["R2"])
    lanes = list(spec["lanes"])
    del lanes[1]  # drop the connector: the lane sequence no longer connects
    spec["lanes"] = lanes
    table["R2"] = spec
    with pytest.raises(ValueError, match=r"route R2: lanes do not connect between lane 0"):
        load_routes(town, table)


def test_bad_entries_raise_clear_errors(town):
    base = dict(route_table(town.name))
    cases = [
        ({"lanes": [("nowhere", "x", 0)]}, "is not in the"),
        ({"start": (1e4, 1e4, 0.0)}, "start .* is not on the first lane"),
        ({"goal": (1e4, 1e4)}, "goal .* is not on the last lane"),
        ({"colour": "red"}, "keys must be"),
    ]
    for patch, msg in cases:
        table = dict(base)
        table["R1"] = {**base["R1"], **patch}
        with pytest.raises(ValueError, match="route R1: .*" + msg):
            load_routes(town, table)
    table = dict(base)
    del table["R5"]
    with pytest.raises(ValueError, match="missing"):
        load_routes(town, table)


def _densify(poly, step=0.5):
    pts = []
    for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / step)))
        pts.append(a + (b - a) * np.linspace(0, 1, n, endpoint=False)[:, None])
    return np.concatenate(pts)


def test_routes_clear_of_solid_structures(town):
    """A 2.1 m wide car on the reference path never touches a wall, barrier, pole or building."""
    from scipy.spatial import cKDTree

    edges = [_densify(s.polygon) for s in town.structures if s.solid]
    edges = np.concatenate(edges)
    for r in town.routes.values():
        d, _ = cKDTree(r.path).query(edges)
        assert d.min() > 1.05 + 0.4, (r.name, d.min())


def test_start_has_room_behind_and_goal_before_lane_end(town):
    for r in town.routes.values():
        first, last = town.lane(r.lanes[0]), town.lane(r.lanes[-1])
        s0, _ = first.local_coordinates(np.array(r.start[:2]))
        s1, _ = last.local_coordinates(np.array(r.goal))
        assert s0 >= 2.0
        assert last.length - s1 >= 10.0
