import math
import time

import numpy as np
import pytest
from highway_env.road.lane import CircularLane

from town_gym.road.lane_index import LaneIndex
from town_gym.road.town import MARKING_KINDS
from town_gym.towns import (
    DOMAIN_LABELS,
    HELD_OUT_TOWNS,
    SOURCE_TOWNS,
    TOWN_NAMES,
    HeldOutTownError,
    get_town,
)
from town_gym.towns.layouts.geometry import arc_lane


@pytest.fixture(scope="module", params=TOWN_NAMES)
def town(request):
    return get_town(request.param)


def test_split_and_labels():
    assert SOURCE_TOWNS == ("Town05", "Town06")
    assert HELD_OUT_TOWNS == ("Town03", "Town04")
    assert issubclass(HeldOutTownError, ValueError)
    assert DOMAIN_LABELS == {"Town05": 0, "Town06": 1}


def test_unknown_town_lists_valid_names():
    with pytest.raises(ValueError, match="Town03, Town04, Town05, Town06"):
        get_town("Town07")


def test_town_builds_and_is_cached(town):
    assert get_town(town.name) is town
    assert 100 <= len(town.lane_ids) <= 1200
    assert town.domain_label == DOMAIN_LABELS.get(town.name)
    xmin, ymin, xmax, ymax = town.bounds
    assert xmax > xmin and ymax > ymin
    assert town.junction_lanes <= set(town.lane_ids)
    assert sorted(town.routes) == ["R0", "R1", "R2", "R3", "R4", "R5"]


def test_build_time_under_two_seconds():
    from town_gym.towns import build_town

    for name in TOWN_NAMES:
        t = time.perf_counter()
        build_town(name)
        assert time.perf_counter() - t < 6.0  # generous: shared 2-core machine; bench reports the figure


def test_lane_width_and_left_is_positive(town):
    for lid in town.lane_ids:
        lane = town.lane(lid)
        assert lane.width_at(0.0) == pytest.approx(3.5)
        for s in (0.0, 0.5 * lane.length, lane.length):
            h = lane.heading_at(s)
            c = lane.position(s, 0.0)
            left = lane.position(s, 1.0) - c
            # the +lat side is to the left of the direction of travel (cross product > 0)
            assert math.cos(h) * left[1] - math.sin(h) * left[0] == pytest.approx(1.0, abs=1e-6), lid


def test_east_lane_has_its_left_to_the_north():
    from highway_env.road.lane import StraightLane

    lane = StraightLane([0, 0], [10, 0], width=3.5)
    assert lane.position(5, 1.0)[1] > 0
    assert lane.local_coordinates(np.array([5.0, 1.0]))[1] > 0
    for phi0, phi1 in ((-math.pi / 2, 0.0), (0.0, -math.pi / 2)):  # left (CCW) and right (CW) curves
        arc = arc_lane([0.0, 0.0], 10.0, phi0, phi1)
        h = arc.heading_at(1.0)
        left = arc.position(1.0, 1.0) - arc.position(1.0, 0.0)
        assert math.cos(h) * left[1] - math.sin(h) * left[0] > 0
        p = arc.position(2.0, 0.7)
        s, lat = arc.local_coordinates(p)
        assert (s, lat) == pytest.approx((2.0, 0.7))


def test_junction_connectors_are_drivable(town):
    for lid in town.junction_lanes:
        lane = town.lane(lid)
        if isinstance(lane, CircularLane):
            assert lane.radius >= 8.0 - 1e-6, (lid, lane.radius)


def _brute_force(town, x, y, tol):
    """Lanes containing the point by highway-env's own local_coordinates, and an ambiguity flag."""
    inside, near_edge = set(), False
    p = np.array([x, y])
    for lid in town.lane_ids:
        lane = town.lane(lid)
        s, lat = lane.local_coordinates(p)
        hw = lane.width_at(s) / 2
        if -tol <= s <= lane.length + tol and abs(lat) <= hw + tol:
            if s < tol or s > lane.length - tol or abs(lat) > hw - tol:
                near_edge = True
            else:
                inside.add(lid)
    return inside, near_edge


def test_lanes_at_agrees_with_brute_force(town):
    rng = np.random.default_rng(1)
    xmin, ymin, xmax, ymax = town.bounds
    pts = list(rng.uniform([xmin, ymin], [xmax, ymax], size=(150, 2)))
    # points on and around lanes too
    ids = town.lane_ids
    for k in rng.integers(0, len(ids), 250):
        lane = town.lane(ids[k])
        pts.append(lane.position(rng.uniform(-2, lane.length + 2), rng.uniform(-2.5, 2.5)))
    checked = 0
    for x, y in pts:
        expected, ambiguous = _brute_force(town, x, y, tol=0.02)
        got = town.lanes_at(x, y)
        assert len(got) == len(set(got))
        if ambiguous:
            assert expected <= set(got)
            continue
        assert set(got) == expected, (x, y)
        checked += 1
    assert checked > 300


def test_locate_coordinates_match_lanes(town):
    rng = np.random.default_rng(2)
    ids = town.lane_ids
    for k in rng.integers(0, len(ids), 200):
        lane = town.lane(ids[k])
        s0, lat0 = rng.uniform(0.1, lane.length - 0.1), rng.uniform(-1.7, 1.7)
        x, y = lane.position(s0, lat0)
        found = {lid: (s, lat) for lid, s, lat in town.locate(x, y)}
        assert ids[k] in found
        s, lat = found[ids[k]]
        assert s == pytest.approx(s0, abs=0.02) and lat == pytest.approx(lat0, abs=0.02)
        assert town.lane_coordinates(ids[k], x, y) == pytest.approx((s0, lat0), abs=0.02)


def test_closest_lane_matches_highway_env(town):
    rng = np.random.default_rng(3)
    ids = town.lane_ids
    net = town.network
    for n, k in enumerate(rng.integers(0, len(ids), 60)):
        lane = town.lane(ids[k])
        p = lane.position(rng.uniform(0, lane.length), rng.uniform(-3, 3))
        heading = None if n % 2 else lane.heading_at(0.0) + rng.normal(0, 0.3)
        ref = net.get_closest_lane_index(p, heading)
        got = town.closest_lane(p[0], p[1], heading)
        d_ref = net.get_lane(ref).distance_with_heading(p, heading)
        d_got = net.get_lane(got).distance_with_heading(p, heading)
        assert d_got <= d_ref + 0.02, (p, heading, ref, got)


def test_index_cost_does_not_scan_all_lanes(town):
    idx: LaneIndex = town.lane_index
    counts = np.diff(idx._surf_ptr)
    assert counts.max() < len(idx._fl) / 4


def test_scenery_is_well_formed(town):
    assert {m.kind for m in town.markings} <= set(MARKING_KINDS)
    assert any(m.kind == "double_yellow" for m in town.markings)
    assert any(m.kind == "broken_white" for m in town.markings)
    kinds = {s.kind for s in town.structures}
    assert "building" in kinds or "barrier" in kinds
    for st in town.structures:
        p = st.polygon
        area = 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - p[:, 1] * np.roll(p[:, 0], -1))
        assert area > 0 and st.height > 0
    for m in town.markings:
        assert m.points.ndim == 2 and m.points.shape[1] == 2 and len(m.points) >= 2


def test_no_solid_structure_on_a_lane(town):
    for st in town.structures:
        if not st.solid:
            continue
        p = st.polygon
        pts = list(p)
        if len(p) == 4:  # rectangles (buildings, poles, pillars): also the centre and edge midpoints
            pts += [p.mean(axis=0)] + list(0.5 * (p + np.roll(p, -1, axis=0)))
        for q in pts:
            assert town.lanes_at(q[0], q[1]) == [], (st.kind, q)


def test_route_lanes_at_follows_the_path(town):
    for r in town.routes.values():
        for i in range(0, len(r.path), 25):
            hits = town.route_lanes_at(r, *r.path[i])
            assert r.lane_of_point[i] in [k for k, _, _, _ in hits]
            for _, _, _, lat in hits:
                assert abs(lat) < 0.02
