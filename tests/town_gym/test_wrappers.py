"""Every standard Gymnasium and SB3 wrapper a user would stack works on the env, episode end included.

The env reports its metrics in ``info["episode_metrics"]`` and leaves ``info["episode"]`` to
RecordEpisodeStatistics / Monitor (Gymnasium 1.x asserts the key is free).
"""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers import (
    FrameStackObservation,
    GrayscaleObservation,
    RecordEpisodeStatistics,
    RecordVideo,
    ResizeObservation,
    TimeLimit,
)
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecFrameStack, VecNormalize

import town_gym  # noqa: F401  (registers the ids)
from town_gym.vehicle.actions import control_to_index

ID = "TownGym/Town05-v0"
HORIZON = 25  # env steps per episode (max_steps): every episode ends quickly, by "timeout" at the latest
DRIVE = control_to_index(0.0, 0.3, 0.0)
SMALL_CAMERA = {"observation": "camera", "camera": {"width": 32, "height": 32}}


def make(**kw):
    return gym.make(ID, max_steps=HORIZON, **kw)


def run_episode(env, seed=0):
    """Step to the episode's end; return the final info (and every observation's shape was fixed)."""
    obs, _ = env.reset(seed=seed, options={"route": "R0"})
    shape = np.asarray(obs).shape
    for _ in range(10 * HORIZON):
        obs, _, term, trunc, info = env.step(DRIVE)
        assert np.asarray(obs).shape == shape
        if term or trunc:
            return info
    raise AssertionError("the episode did not end")


def check_metrics(info):
    ep = info["episode_metrics"]
    assert {"success", "termination", "distance_m", "collisions", "lane_invasions"} <= set(ep)


def test_env_keeps_off_the_episode_key():
    info = run_episode(make(observation="state"))
    check_metrics(info)
    assert "episode" not in info


def test_record_episode_statistics():
    env = RecordEpisodeStatistics(make(observation="state"))
    info = run_episode(env)
    check_metrics(info)
    assert info["episode"]["l"] <= HORIZON and np.isfinite(info["episode"]["r"])
    info = run_episode(env, seed=1)  # a second episode through the same wrapper
    assert len(env.return_queue) == 2


def test_record_episode_statistics_in_make_vec():
    envs = gym.make_vec(
        ID,
        num_envs=2,
        vectorization_mode="sync",
        wrappers=[RecordEpisodeStatistics],
        max_steps=HORIZON,
        observation="state",
    )
    envs.reset(seed=0)
    for _ in range(HORIZON + 2):
        _, _, term, trunc, infos = envs.step(np.full(2, DRIVE))
        if (term | trunc).any():
            break
    assert (term | trunc).all()
    assert "episode" in infos and infos["_episode"].all() and (infos["episode"]["l"] > 0).all()
    assert infos["_episode_metrics"].all()
    envs.close()


def test_sb3_monitor(tmp_path):
    env = Monitor(make(observation="state"), filename=str(tmp_path / "monitor"))
    info = run_episode(env)
    check_metrics(info)
    assert set(info["episode"]) == {"r", "l", "t"} and info["episode"]["l"] <= HORIZON
    assert (tmp_path / "monitor.monitor.csv").read_text().count("\n") == 3  # comment, header, 1 episode


def test_time_limit_truncates_first():
    env = TimeLimit(make(observation="state"), max_episode_steps=5)
    env.reset(seed=0)
    steps = [env.step(DRIVE) for _ in range(5)]
    assert [s[2:4] for s in steps] == [(False, False)] * 4 + [(False, True)]
    # a TimeLimit shorter than max_steps truncates before the env's own end: no metrics yet
    assert "episode_metrics" not in steps[-1][-1]


def test_resize_observation():
    import cv2  # noqa: F401  (the dev extra installs opencv; ResizeObservation needs it)
    env = GrayscaleObservation(ResizeObservation(make(**SMALL_CAMERA), (16, 16)), keep_dim=True)
    assert env.observation_space.shape == (16, 16, 1)
    check_metrics(run_episode(env))


def test_grayscale_and_frame_stack():
    env = GrayscaleObservation(make(**SMALL_CAMERA), keep_dim=True)
    assert env.observation_space.shape == (32, 32, 1)
    check_metrics(run_episode(env))
    env = FrameStackObservation(make(**SMALL_CAMERA), stack_size=4)
    assert env.observation_space.shape == (4, 32, 32, 3)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (4, 32, 32, 3) and env.observation_space.contains(obs)
    check_metrics(run_episode(env))


def test_record_video(tmp_path, monkeypatch):
    pytest.importorskip("moviepy")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    env = RecordVideo(
        make(observation="state", render_mode="rgb_array"),
        str(tmp_path / "v"),
        episode_trigger=lambda e: True,
    )
    check_metrics(run_episode(env))
    env.close()
    videos = list((tmp_path / "v").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


def test_sb3_vec_normalize_and_frame_stack():
    venv = VecNormalize(DummyVecEnv([lambda: Monitor(make(observation="state"))] * 2))
    venv.reset()
    ended = np.zeros(2, bool)
    for _ in range(HORIZON + 1):
        obs, _, dones, infos = venv.step(np.full(2, DRIVE))
        for i in np.flatnonzero(dones):
            ended[i] = True
            check_metrics(infos[i])
            assert "terminal_observation" in infos[i] and "episode" in infos[i]
    assert ended.all() and np.isfinite(obs).all()
    venv.close()
    venv = VecFrameStack(DummyVecEnv([lambda: make(**SMALL_CAMERA)] * 2), n_stack=3)
    obs = venv.reset()
    assert obs.shape == (2, 32, 32, 9)
    for _ in range(HORIZON):
        obs, _, dones, infos = venv.step(np.full(2, DRIVE))
    assert dones.all() and obs.shape == (2, 32, 32, 9)
    check_metrics(infos[0])
    venv.close()
