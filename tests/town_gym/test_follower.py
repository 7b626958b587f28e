"""The privileged route follower completes every route of every built town."""

import gymnasium as gym
import pytest

import town_gym  # noqa: F401
from town_gym.config import available_towns
from town_gym.follower import RouteFollower

BUILT = list(available_towns())
CASES = [(t, f"R{k}") for t in BUILT for k in range(6)]


@pytest.fixture(scope="module")
def envs():
    return {t: gym.make(f"TownGym/{t}-v0") for t in BUILT}


@pytest.mark.parametrize("town,route", CASES)
def test_follower_completes_route(envs, town, route):
    env = envs[town]
    env.reset(seed=0, options={"route": route})
    follower = RouteFollower()
    off_road = wrong_lane = 0
    while True:
        obs, reward, terminated, truncated, info = env.step(follower.act(env.unwrapped))
        off_road += info["off_road"]
        wrong_lane += info["wrong_lane"]
        if terminated or truncated:
            break
    ep = info["episode"]
    assert ep["termination"] == "goal", ep
    assert ep["success"] and ep["collisions"] == 0
    assert off_road == 0 and wrong_lane == 0
    assert ep["distance_m"] > 0.9 * env.unwrapped.route.length
    assert ep["mean_off_center_m"] < 0.3
