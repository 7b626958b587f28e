import copy
import math
import shutil

import numpy as np
import pytest
from highway_env.road.lane import StraightLane

import town_gym.routes as routes_mod
from town_gym.angles import wrap_angle
from town_gym.routes import (
    MAX_LENGTH,
    MIN_LENGTH,
    MIN_TURN_DEG,
    ROUTE_NAMES,
    format_route_file,
    load_routes,
    route_file,
    route_table,
    route_turn_deg,
)
from town_gym.routes.__main__ import main as routes_main
from town_gym.towns import TOWN_NAMES, get_town

SIGNATURE = {
    "Town03": {"roundabout", "five_leg_junction", "tunnel"},
    "Town04": {"slip_road", "exit_ramp", "entrance_ramp", "town"},
    "Town05": {"cross_junction", "ring_highway", "bridge"},
    "Town06": {"exit_ramp", "entrance_ramp", "michigan_left", "turn_lane"},
}


@pytest.fixture(scope="module", params=TOWN_NAMES)
def town(request):
    return get_town(request.param)


@pytest.fixture(scope="module")
def town03():
    return get_town("Town03")


def test_six_routes_with_lengths(town):
    assert tuple(town.routes) == ROUTE_NAMES
    lengths = [r.length for r in town.routes.values()]
    for r in town.routes.values():
        assert r.town == town.name
        assert MIN_LENGTH <= r.length <= MAX_LENGTH
        assert r.description and "\n" not in r.description
    assert 120.0 <= np.mean(lengths) <= 140.0, lengths  # the paper implies about 130 m


def test_every_route_needs_steering(town):
    for r in town.routes.values():
        assert route_turn_deg(r) >= MIN_TURN_DEG, r.name
        assert {"left_turn", "right_turn", "curve", "u_turn"} & set(r.tags), (r.name, r.tags)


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
        assert max(abs(wrap_angle(a - b)) for a, b in zip(mid, r.heading[:-1], strict=True)) < 0.1
        assert np.hypot(*(r.path[0] - r.start[:2])) < 0.05
        assert np.hypot(*(r.path[-1] - np.array(r.goal))) < 0.05
        assert len(r.lane_of_point) == len(r.path)
        # drivable: curvature radius >= 8 m everywhere
        dh = np.array([abs(wrap_angle(d)) for d in np.diff(r.heading)])
        ds = np.diff(r.s)
        assert (dh / ds).max() <= 1 / 8.0 + 1e-3


def test_start_and_goal_on_their_lanes(town):
    for r in town.routes.values():
        first, last = town.lane(r.lanes[0]), town.lane(r.lanes[-1])
        s, lat = first.local_coordinates(np.array(r.start[:2]))
        assert s >= 2.0 and abs(lat) < 0.01
        assert abs(wrap_angle(r.start[2] - first.heading_at(s))) < 1e-3
        s, lat = last.local_coordinates(np.array(r.goal))
        assert s <= last.length - 10.0 and abs(lat) < 0.01
        assert r.lanes[0] in town.lanes_at(*r.start[:2])
        assert r.lanes[-1] in town.lanes_at(*r.goal)


def test_tag_coverage(town):
    tags = set().union(*(r.tags for r in town.routes.values()))
    assert {"left_turn", "right_turn"} <= tags
    assert SIGNATURE[town.name] <= tags, (town.name, tags)


def test_turn_routes_use_junction_lanes(town):
    for r in town.routes.values():
        if "left_turn" in r.tags or "right_turn" in r.tags:
            assert any(lid in town.junction_lanes for lid in r.lanes)


def test_file_is_canonical(town):
    """The file is exactly what the writer makes of its routes: waypoints up to date, stable order."""
    assert route_file(town.name).read_text(encoding="utf-8") == format_route_file(town, town.routes)


def _broken(town, name, **patch):
    table = copy.deepcopy(route_table(town.name))
    table[name].update(patch)
    return table


def test_broken_lanes_name_route_and_break(town03):
    table = copy.deepcopy(route_table("Town03"))
    del table["R2"]["lanes"][1]  # drop the connector: the lane sequence no longer connects
    with pytest.raises(ValueError, match=r"^Town03 route R2: lanes do not connect between lane 0"):
        load_routes(town03, table)


@pytest.mark.parametrize(
    ("patch", "msg"),
    [
        ({"lanes": [["nowhere", "x", 0]]}, r"lane 0 \('nowhere', 'x', 0\) is not in the Town03 network"),
        ({"lanes": [["a", "b"]]}, r"lane 0 .* is not a \[from, to, index\] id"),
        ({"lanes": []}, "lanes must be a non-empty list"),
        ({"start": {"x": 1e4, "y": 1e4, "heading_deg": 0.0}}, "start .* is not on the first lane"),
        ({"start": {"x": 1.0, "y": 2.0}}, "start must be"),
        ({"goal": {"x": 1e4, "y": 1e4}}, "goal .* is not on the last lane"),
        ({"tags": []}, "tags must be a non-empty list"),
        ({"description": "two\nlines"}, "description must be one line"),
        ({"waypoints": [[0.0, 0.0, 0.0]]}, "waypoints must be a list of"),
    ],
)
def test_bad_entries_raise_one_line_errors(town03, patch, msg):
    with pytest.raises(ValueError, match="^Town03 route R1: " + msg) as err:
        load_routes(town03, _broken(town03, "R1", **patch))
    assert "\n" not in str(err.value)


def test_unknown_and_missing_keys(town03):
    table = _broken(town03, "R1", colour="red")
    with pytest.raises(ValueError, match="^Town03 route R1: keys must be description, tags, start"):
        load_routes(town03, table)
    table = copy.deepcopy(route_table("Town03"))
    del table["R4"]["waypoints"]
    with pytest.raises(ValueError, match="^Town03 route R4: keys must be"):
        load_routes(town03, table)
    del table["R5"]
    with pytest.raises(ValueError, match=r"^Town03 routes must be exactly R0, .*missing \['R5'\]"):
        load_routes(town03, table)


def _straight_lane(town, min_length):
    for lid, lane in zip(town.lane_ids, town.lane_index.lanes, strict=True):
        if type(lane) is StraightLane and lane.length >= min_length and lid not in town.junction_lanes:
            return lid, lane
    raise AssertionError("no long straight lane")


def test_length_and_heading_change_rules(town03):
    lid, lane = _straight_lane(town03, 150.0)
    h = math.degrees(lane.heading_at(0.0))

    def on_lane(s_start, s_goal):
        p, g = lane.position(s_start, 0.0), lane.position(s_goal, 0.0)
        return {"lanes": [list(lid)], "start": {"x": float(p[0]), "y": float(p[1]), "heading_deg": h},
                "goal": {"x": float(g[0]), "y": float(g[1])}, "waypoints": []}

    with pytest.raises(ValueError, match=r"^Town03 route R3: length 48.0 m is outside 90-180 m$"):
        load_routes(town03, _broken(town03, "R3", **on_lane(2.0, 50.0)))
    with pytest.raises(ValueError, match=r"^Town03 route R3: largest heading change 0.0 deg is below 45 deg"):
        load_routes(town03, _broken(town03, "R3", **on_lane(2.0, 140.0)))


def test_waypoint_errors(town03):
    good = route_table("Town03")["R0"]["waypoints"]
    shifted = copy.deepcopy(good)
    shifted[3][0] += 0.5
    with pytest.raises(ValueError, match=r"^Town03 route R0: waypoint 3 .* is 0.50 m off the lanes' centre"):
        load_routes(town03, _broken(town03, "R0", waypoints=shifted))
    with pytest.raises(ValueError, match=r"^Town03 route R0: .* m between waypoints 3 and 4 .* than 15 m"):
        load_routes(town03, _broken(town03, "R0", waypoints=good[:4] + good[6:]))
    with pytest.raises(ValueError, match="^Town03 route R0: waypoints must follow the route from start"):
        load_routes(town03, _broken(town03, "R0", waypoints=good[::-1]))


@pytest.fixture
def route_dir(tmp_path, monkeypatch):
    for name in TOWN_NAMES:
        shutil.copy(route_file(name), tmp_path / route_file(name).name)
    monkeypatch.setattr(routes_mod, "ROUTE_DIR", tmp_path)
    return tmp_path


@pytest.mark.parametrize(
    ("text", "msg"),
    [
        (None, r"cannot be read \(No such file or directory\)"),
        ("town: Town03\nroutes: {R0: [1, 2}\n", "is not valid YAML at line 2"),
        ("- 1\n- 2\n", "must be a mapping with exactly the keys 'town' and 'routes'"),
        ("town: Town05\nroutes: {}\n", "says town: 'Town05', expected 'Town03'"),
    ],
)
def test_bad_files_raise_one_line_errors(route_dir, text, msg):
    path = route_dir / "town03.yaml"
    if text is None:
        path.unlink()
    else:
        path.write_text(text)
    with pytest.raises(ValueError, match=r"^Town03 route file .*town03.yaml " + msg) as err:
        route_table("Town03")
    assert "\n" not in str(err.value)


def test_write_waypoints_restores_the_file(route_dir, capsys):
    path = route_dir / "town04.yaml"
    original = path.read_text()
    edited = original.replace("waypoints:\n    - [", "waypoints:\n    - [1000.0, 1000.0]\n    - [", 1)
    assert edited != original
    path.write_text(edited)
    assert routes_main(["Town04"]) == 1  # validation names the stray waypoint
    assert "error: Town04 route R0: waypoint 0 (1000.00, 1000.00)" in capsys.readouterr().err
    assert routes_main(["Town04", "--write-waypoints"]) == 0
    assert path.read_text() == original
    assert sorted(p.name for p in route_dir.iterdir()) == sorted(route_file(n).name for n in TOWN_NAMES)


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
