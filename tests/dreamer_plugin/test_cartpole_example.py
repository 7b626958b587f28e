"""examples/train_dreamer_cartpole.py records why each evaluation episode ended."""

import gymnasium as gym
import numpy as np
import pytest


@pytest.fixture(scope="module")
def example(load_example):
    return load_example("train_dreamer_cartpole")


def _end(env, state, action):
    env.reset(seed=0)
    env.unwrapped.state = np.array(state, dtype=np.float64)
    while True:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            return env.ends[-1]


def test_episode_ends_name_the_cart_the_pole_and_the_time_limit(example):
    env = example.EpisodeEnds(gym.make("CartPole-v1"))
    assert _end(env, (2.35, 3.0, 0.0, 0.0), 1) == (1, "cart position")  # drives off the track
    assert _end(env, (0.0, 0.0, 0.19, 1.5), 0) == (1, "pole angle")  # the pole falls past 12 deg
    short = example.EpisodeEnds(gym.make("CartPole-v1", max_episode_steps=2))
    assert _end(short, (0.0, 0.0, 0.0, 0.0), 0) == (2, "time limit")
    ends = [(1, "pole angle"), (5, "pole angle"), (500, "time limit"), (9, "cart position"), (3, "pole")]
    assert example.ends_by_evaluation(ends, 2) == [{"pole angle": 2}, {"time limit": 1, "cart position": 1}]
