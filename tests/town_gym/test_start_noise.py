import math

import gymnasium as gym
import pytest

import town_gym  # noqa: F401


def start_pose(seed, **kw):
    env = gym.make("TownGym/Town05-v0", observation="state", route="R0", **kw).unwrapped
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
        assert abs((yaw - yaw0 + math.pi) % (2 * math.pi) - math.pi) <= 0.2 + 1e-12


def test_noisy_start_stays_on_the_route_lane():
    env, _ = start_pose(1, start_lateral_noise=0.7)
    obs, r, term, trunc, info = env.step(3 * 21 + 10)  # straight, no throttle or brake
    assert not info["off_road"] and not info["wrong_lane"] and abs(info["lateral_offset"]) <= 0.7 + 1e-6


@pytest.mark.parametrize("kw", [dict(start_lateral_noise=-0.1), dict(start_lateral_noise=2.0),
                                dict(start_heading_noise=1.0), dict(start_heading_noise="0.1")])
def test_bad_start_noise_is_a_clear_error(kw):
    with pytest.raises(ValueError, match=next(iter(kw))):
        gym.make("TownGym/Town05-v0", observation="state", **kw)

