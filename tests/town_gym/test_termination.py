import math

import numpy as np
import pytest
from straight_road import W, straight_road_network  # tests/town_gym/straight_road.py

from town_gym.road.collision import StructureIndex, box_polygon_overlap, boxes_overlap, point_in_polygon
from town_gym.road.lane_monitor import LaneMonitor
from town_gym.task.termination import MODES, TerminationTracker
from town_gym.towns import TOWN_NAMES
from town_gym.vehicle.dynamics import EgoState

DT = 0.05
CLEAN = dict(off_road=False, wrong_lane=False, speed_kmh=20.0, n_collisions=0, goal=False, overshoot=False)


def run_until_end(tr, n=5000, **kw):
    flags = dict(CLEAN)
    flags.update(kw)
    for t in range(1, n + 1):
        mode, trunc = tr.update(**flags)
        if mode is not None:
            return t, mode, trunc
    return None


def test_timeout_truncates_at_max_steps():
    assert run_until_end(TerminationTracker(DT, 2000)) == (2000, "timeout", True)


def test_off_road_after_grace_plus_one_second():
    assert run_until_end(TerminationTracker(DT), off_road=True) == (40, "off_road", False)


def test_wrong_lane_after_grace_plus_three_seconds():
    assert run_until_end(TerminationTracker(DT), wrong_lane=True) == (80, "wrong_lane", False)


def test_off_road_must_be_continuous():
    tr = TerminationTracker(DT)
    for _ in range(20):
        tr.update(**CLEAN)  # grace over
    for _ in range(19):
        assert tr.update(**{**CLEAN, "off_road": True})[0] is None
    assert tr.update(**CLEAN)[0] is None  # back on the road resets the timer
    for _ in range(19):
        assert tr.update(**{**CLEAN, "off_road": True})[0] is None
    assert tr.update(**{**CLEAN, "off_road": True})[0] == "off_road"


def test_off_road_late_in_episode_takes_one_second():
    tr = TerminationTracker(DT)
    for _ in range(100):
        tr.update(**CLEAN)
    assert run_until_end(tr, off_road=True)[:2] == (20, "off_road")


def test_low_speed_has_no_grace():
    assert run_until_end(TerminationTracker(DT), speed_kmh=0.0) == (200, "low_speed", False)
    assert run_until_end(TerminationTracker(DT), speed_kmh=0.99)[1] == "low_speed"
    assert run_until_end(TerminationTracker(DT, 1000), speed_kmh=1.0)[1] == "timeout"


def test_immediate_modes_and_priority():
    assert run_until_end(TerminationTracker(DT), n_collisions=1) == (1, "collision", False)
    assert run_until_end(TerminationTracker(DT), goal=True) == (1, "goal", False)
    assert run_until_end(TerminationTracker(DT), overshoot=True) == (1, "overshoot", False)
    assert run_until_end(TerminationTracker(DT), goal=True, n_collisions=2)[1] == "collision"
    assert run_until_end(TerminationTracker(DT), goal=True, overshoot=True)[1] == "goal"
    assert MODES[0] == "collision"


def test_reset_clears_timers():
    tr = TerminationTracker(DT)
    for _ in range(150):
        tr.update(**{**CLEAN, "speed_kmh": 0.0})
    tr.reset()
    assert (tr.t, tr.n_slow, tr.n_off, tr.n_wrong) == (0, 0, 0, 0)


SQUARE = ((0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0))
L_SHAPE = ((0.0, 0.0), (10.0, 0.0), (10.0, 2.0), (2.0, 2.0), (2.0, 10.0), (0.0, 10.0))


def box(x, y, yaw, length=4.0, width=2.0):
    return EgoState(x, y, yaw, 0.0, length, width)


def overlap(b, poly):
    return box_polygon_overlap(b.x, b.y, b.yaw, b.length, b.width, b.corners(), poly)


def test_point_in_polygon():
    assert point_in_polygon(5, 5, SQUARE) and not point_in_polygon(11, 5, SQUARE)
    assert point_in_polygon(1, 5, L_SHAPE) and not point_in_polygon(5, 5, L_SHAPE)


@pytest.mark.parametrize("b,expected", [
    (box(5, 5, 0.3), True),            # box inside
    (box(-5, 5, 0.0), False),          # clear of it
    (box(-1.5, 5, 0.0), True),         # front corners inside
    (box(-2.1, 5, 0.0), False),        # 0.1 m short
    (box(5, -1.2, 0.0), False),
    (box(5, -0.9, 0.0), True),         # box edge crosses the bottom edge
    (box(5, 5, 0.0, 30.0, 1.0), True),  # crossing box with no vertex inside either way
])
def test_box_polygon_overlap(b, expected):
    assert overlap(b, SQUARE) is expected


def test_non_convex_polygon():
    assert not overlap(box(6, 6, math.pi / 4, 3.0, 1.0), L_SHAPE)  # in the notch
    assert overlap(box(6, 1, 0.0), L_SHAPE)
    # a diamond whose vertex pokes into the notch region only
    assert overlap(box(2.5, 6, 0.0, 1.5, 1.0), L_SHAPE)


def test_boxes_overlap():
    assert boxes_overlap(box(0, 0, 0), box(3.9, 0, 0))
    assert not boxes_overlap(box(0, 0, 0), box(4.1, 0, 0))
    assert boxes_overlap(box(0, 0, 0), box(3.0, 2.0, math.pi / 4))


class _S:
    def __init__(self, poly, solid=True, kind="building"):
        self.polygon, self.solid, self.kind = poly, solid, kind


def test_structure_index_queries_local_cells():
    far = tuple((x + 1000.0, y) for x, y in SQUARE)
    idx = StructureIndex([_S(SQUARE), _S(far), _S(L_SHAPE, solid=False)], cell=20.0)
    assert len(idx) == 2
    b = box(-1.5, 5, 0.0)
    assert idx.overlapping(b.x, b.y, b.yaw, b.length, b.width, b.corners()) == [0]
    b = box(1005, 5, 0.0)
    assert idx.overlapping(b.x, b.y, b.yaw, b.length, b.width, b.corners()) == [1]
    b = box(500, 500, 0.0)
    assert idx.overlapping(b.x, b.y, b.yaw, b.length, b.width, b.corners()) == []


def test_structure_index_agrees_with_exact_overlap():
    rng = np.random.default_rng(0)
    # a long thin wavy barrier (many vertices), a big building, an L-shaped block and a small pole
    xs = np.linspace(0.0, 120.0, 150)
    top = np.c_[xs, 2.0 * np.sin(xs / 10.0) + 0.3]
    bottom = np.c_[xs[::-1], 2.0 * np.sin(xs[::-1] / 10.0) - 0.3]
    barrier = np.r_[top, bottom]
    building = np.array([[20.0, 10.0], [60.0, 10.0], [60.0, 40.0], [20.0, 40.0]])
    l_block = np.array(L_SHAPE) + np.array([70.0, 10.0])
    pole = np.array([[90.0, 30.0], [90.3, 30.0], [90.3, 30.3], [90.0, 30.3]])
    polys = [barrier, building, l_block, pole]
    idx = StructureIndex([_S(p) for p in polys])
    hits = 0
    for _ in range(800):
        b = box(rng.uniform(-5, 125), rng.uniform(-8, 45), rng.uniform(-np.pi, np.pi))
        got = idx.overlapping(b.x, b.y, b.yaw, b.length, b.width, b.corners())
        want = [k for k, p in enumerate(polys) if overlap(b, [tuple(v) for v in p])]
        assert got == want, (b, got, want)
        hits += bool(want)
    assert hits > 80
    inside = box(40.0, 25.0, 0.3)  # wholly inside the building
    assert idx.overlapping(inside.x, inside.y, inside.yaw, 4.0, 2.0, inside.corners()) == [1]
    around = box(90.15, 30.15, 0.0)  # the pole wholly inside the box
    assert idx.overlapping(around.x, around.y, 0.0, 4.0, 2.0, around.corners()) == [3]


@pytest.mark.parametrize("town_name", TOWN_NAMES)
def test_lane_monitor_lateral_matches_highway_env(town_name):
    from town_gym.towns import get_town

    town = get_town(town_name)
    mon = LaneMonitor(town)
    rng = np.random.default_rng(0)
    for _ in range(300):
        lane_id = town.lane_ids[int(rng.integers(len(town.lane_ids)))]
        lane = town.lane(lane_id)
        x, y = lane.position(rng.uniform(0, lane.length), rng.uniform(-3.0, 3.0))
        want = lane.local_coordinates(np.array([x, y]))[1]
        assert mon._lateral(lane_id, float(x), float(y)) == pytest.approx(want, abs=1e-9)


# ---------------------------------------------------------------------------------------------
# Lane invasion, CARLA's sensor (see docs/metrics.md): corners between two steps, one event per step


LEN, WID = 4.72, 2.09


def invasion_town(junction=(), overpass=False):
    """A 300 m east-west road: eastbound lanes (a,b,0) at y=-1.75 (next to the double yellow line at
    y=0) and (a,b,1) at y=-5.25 (outer edge y=-7), westbound (b,a,0) at 1.75 and (b,a,1) at 5.25;
    (b,c,1) and (b,c,0) continue (a,b,0) and (a,b,1) east of x=300. ``overpass`` adds a one-lane
    north-south road (o,p,0) crossing it at x=100 (another level: no junction)."""
    from highway_env.road.lane import StraightLane

    from town_gym.road.town import Town

    net = straight_road_network()
    if overpass:
        net.add_lane("o", "p", StraightLane([100.0, -50.0], [100.0, 50.0], width=W))
    return Town("Town05", 0, net, [], [], [], [], list(junction))


def drive(mon, states):
    """Reset on the first state, update through the rest: (events, crossings) per update."""
    mon.reset(states[0])
    out = []
    for s in states[1:]:
        out.append((mon.update(s), mon.crossings))
    return out


def slanted(y0, y1, yaw_deg=5.0, dy=0.05):
    yaw = math.radians(yaw_deg)
    sgn = 1.0 if y1 > y0 else -1.0
    return [EgoState(20.0 + abs(y - y0) / math.tan(yaw), y, sgn * yaw, 5.0, LEN, WID)
            for y in np.arange(y0, y1 + sgn * 1e-9, sgn * dy)]


def test_a_lane_change_is_one_event_per_corner_crossing():
    # from the outer eastbound lane across the lane marking (y=-3.5) and the double yellow line (y=0)
    states = slanted(-5.25, 1.75)
    steps = drive(LaneMonitor(invasion_town()), states)
    assert [c for _, c in steps] == [e for e, _ in steps]  # one corner per step at a time at 5 deg
    hits = [k for k, (e, _) in enumerate(steps) if e]
    assert len(hits) == 8  # 4 corners x 2 markings
    for marking, group in ((-3.5, hits[:4]), (0.0, hits[4:])):
        for k in group:  # on each event step some corner passed the marking
            before, after = states[k].corners(), states[k + 1].corners()
            assert any(b[1] <= marking < a[1] for b, a in zip(before, after, strict=True))


def test_corners_crossing_on_one_step_are_one_event():
    mon = LaneMonitor(invasion_town())
    left, over = EgoState(50.0, -5.25, 0.0, 5.0, LEN, WID), EgoState(50.3, -4.0, 0.0, 5.0, LEN, WID)
    mon.reset(left)
    assert mon.update(over) == 1 and mon.crossings == 2  # both left corners went over y = -3.5


def test_over_the_line_and_back_is_two_events():
    mon = LaneMonitor(invasion_town())
    xs = np.arange(20.0, 120.0, 0.25)
    ys = -5.25 + 1.6 * np.sin(np.pi * (xs - 20.0) / 100.0)  # the left corners reach y = -2.6 and return
    heading = np.arctan(1.6 * np.pi / 100.0 * np.cos(np.pi * (xs - 20.0) / 100.0))
    states = [EgoState(float(x), float(y), float(h), 5.0, LEN, WID)
              for x, y, h in zip(xs, ys, heading, strict=True)]
    steps = drive(mon, states)
    assert sum(e for e, _ in steps) == 4  # front-left and rear-left corner, out and back
    assert sum(c for _, c in steps) == 4


def test_leaving_and_reentering_the_road_counts():
    mon = LaneMonitor(invasion_town())
    out = slanted(-5.25, -7.5, yaw_deg=3.0)
    back = [EgoState(s.x + 200.0, 2 * -7.5 - s.y, -s.yaw, 5.0, LEN, WID) for s in out[::-1]]
    steps = drive(mon, out + back)
    assert sum(e for e, _ in steps) == 4  # the two right corners leave over the road edge and come back


def test_no_event_inside_a_junction():
    steps = drive(LaneMonitor(invasion_town(junction=[("a", "b", 0)])), slanted(-5.25, -0.5))
    assert sum(e for e, _ in steps) == 0


def test_straddling_through_a_lane_sequence_node_is_no_event():
    mon = LaneMonitor(invasion_town())
    states = [EgoState(float(x), -3.9, 0.0, 5.0, LEN, WID) for x in np.arange(250.0, 350.0, 0.25)]
    assert sum(e for e, _ in drive(mon, states)) == 0  # already straddling at reset: no event then either
    states = [EgoState(250.0, -5.25, 0.0, 5.0, LEN, WID)] + states  # from the lane centre
    assert sum(e for e, _ in drive(mon, states)) == 1


def test_a_crossing_road_on_another_level_is_not_a_lane():
    mon = LaneMonitor(invasion_town(overpass=True))
    xs = np.arange(80.0, 120.0, 0.25)
    assert sum(e for e, _ in drive(mon, [EgoState(float(x), -5.25, 0.0, 5.0, LEN, WID) for x in xs])) == 0
    # the right corners over the outer edge (y = -7.35) pass under the crossing road: they stay off-road
    # (entering and leaving that road would be two events)
    assert sum(e for e, _ in drive(mon, [EgoState(float(x), -6.3, 0.0, 5.0, LEN, WID) for x in xs])) == 0


@pytest.mark.parametrize("town_name", TOWN_NAMES)
def test_the_route_follower_crosses_no_marking(town_name):
    import gymnasium as gym

    from town_gym.vehicle.follower import RouteFollower

    # built-in towns (the real ones have a few crossings: docs/opendrive.md, "Built-in and real towns")
    env = gym.make(f"TownGym/{town_name}-v0", observation="state", start_lateral_noise=0.3,
                   start_longitudinal_noise=2.0, start_heading_noise=0.1, map="builtin").unwrapped
    for route in sorted(env._town(town_name).routes):
        env.reset(seed=1, options={"route": route})
        follower = RouteFollower()
        while True:
            _, _, term, trunc, info = env.step(follower.act(env))
            assert info["n_invasions"] == 0, f"{town_name} {route} step {info['step']}"
            if term or trunc:
                break
        assert info["termination"] == "goal"
