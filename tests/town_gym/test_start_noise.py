import math

import gymnasium as gym
import numpy as np
import pytest

import town_gym  # noqa: F401
from town_gym.angles import wrap_angle
from town_gym.routes import MIN_START_S


def start_pose(seed, town="Town05", route="R0", **kw):
    env = gym.make(f"TownGym/{town}-v0", observation="state", route=route, **kw).unwrapped
    env.reset(seed=seed)
    return env, (env.ego.x, env.ego.y, env.ego.yaw)


def test_default_start_is_the_routes_start_pose():
    env, pose = start_pose(0)
    assert pose == pytest.approx(env.route.start)


def test_start_noise_is_seeded_bounded_and_lateral():
    kw = dict(start_lateral_noise=0.5, start_heading_noise=0.2)
    env, a = start_pose(3, **kw)
    _, b = start_pose(3, **kw)
    _, c = start_pose(4, **kw)
    assert a == b and a != c
    x0, y0, yaw0 = env.route.start
    for seed in range(20):
        _, (x, y, yaw) = start_pose(seed, **kw)
        along = (x - x0) * math.cos(yaw0) + (y - y0) * math.sin(yaw0)
        left = -(x - x0) * math.sin(yaw0) + (y - y0) * math.cos(yaw0)
        assert abs(along) < 1e-9 and abs(left) <= 0.5
        assert abs(wrap_angle(yaw - yaw0)) <= 0.2 + 1e-12


def test_noisy_start_stays_on_the_route_lane():
    env, _ = start_pose(1, start_lateral_noise=0.7)
    obs, r, term, trunc, info = env.step(3 * 21 + 10)  # straight, no throttle or brake
    assert not info["off_road"] and not info["wrong_lane"] and abs(info["lateral_offset"]) <= 0.7 + 1e-6


def test_longitudinal_noise_moves_the_start_along_its_lane():
    # built-in Town05 R0 starts on a straight lane: the shifted start keeps lat 0 and the heading
    x0, y0, yaw0 = start_pose(0, map="builtin")[0].route.start
    offsets = []
    for seed in range(30):
        env, (x, y, yaw) = start_pose(seed, start_longitudinal_noise=2.0, map="builtin")
        lane = env.town.lane(env.route.lanes[0])
        s0, _ = lane.local_coordinates(np.array([x0, y0]))
        s, lat = lane.local_coordinates(np.array([x, y]))
        assert abs(lat) < 1e-9 and yaw == pytest.approx(yaw0)
        offsets.append(s - s0)
    assert max(offsets) <= 2.0 and min(offsets) >= -2.0
    assert min(offsets) < -1.0 and max(offsets) > 1.0  # both ways (Town05 R0 starts 5 m into its lane)


def test_a_start_shifted_backwards_stays_on_the_first_lane():
    # Town03 R1 starts 3 m into a 10 m lane: a backward shift is cut at the validator's minimum s
    for seed in range(40):
        env, (x, y, yaw) = start_pose(seed, town="Town03", route="R1", start_longitudinal_noise=5.0,
                                      start_lateral_noise=0.3, start_heading_noise=0.1)
        lane = env.town.lane(env.route.lanes[0])
        s, lat = lane.local_coordinates(np.array([x, y]))
        assert MIN_START_S - 1e-9 <= s <= lane.length and abs(lat) <= 0.3 + 1e-9
        assert env.route.lanes[0] in env.town.lanes_at(x, y)


def test_longitudinal_noise_leaves_the_other_draws_unchanged():
    kw = dict(start_lateral_noise=0.3, start_heading_noise=0.1)
    _, (_, _, yaw_a) = start_pose(7, **kw)
    _, (_, _, yaw_b) = start_pose(7, start_longitudinal_noise=2.0, **kw)
    assert yaw_a == yaw_b  # straight first lane: the heading offset is the same draw


@pytest.mark.parametrize("kw", [dict(start_lateral_noise=-0.1), dict(start_lateral_noise=2.0),
                                dict(start_heading_noise=1.0), dict(start_heading_noise="0.1"),
                                dict(start_longitudinal_noise=-1.0), dict(start_longitudinal_noise=6.0),
                                dict(start_longitudinal_noise=True)])
def test_bad_start_noise_is_a_clear_error(kw):
    with pytest.raises(ValueError, match=next(iter(kw))):
        gym.make("TownGym/Town05-v0", observation="state", **kw)

