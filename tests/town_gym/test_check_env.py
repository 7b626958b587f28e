"""Gymnasium's and SB3's env checkers on every registered id whose towns are built; vector envs; seeding."""
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from town_gym import ENV_TOWNS

IDS = list(ENV_TOWNS)


def test_every_id_is_registered():
    for env_id in ENV_TOWNS:
        assert env_id in gym.registry
        assert gym.spec(env_id).max_episode_steps == 2000
    builtin = {f"TownGym/Town0{k}-v0" for k in (3, 4, 5, 6)}
    builtin |= {"TownGym/SourceTowns-v0", "TownGym/HeldOutTowns-v0"}
    carla = {f"TownGym/CarlaTown0{k}-v0" for k in range(1, 8)} | {
        f"TownGym/Carla{pool}-v0" for pool in ("SourceTowns", "HeldOutTowns", "ExtraTowns")
    }
    assert set(ENV_TOWNS) == builtin | carla


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any checker warning fails the test
        gym_check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(env, warn=True)
    env.close()


def test_subproc_vec_env_with_module_prefix():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = make_vec_env("town_gym:TownGym/Town05-v0", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
    try:
        obs = venv.reset()
        assert obs.shape == (2, 128, 128, 3) and obs.dtype == np.uint8  # the default camera
        for _ in range(5):
            obs, rewards, dones, infos = venv.step(np.array([3 * 21 + 20, 3 * 21 + 15]))
        assert all(i["town"] == "Town05" for i in infos)
    finally:
        venv.close()


def test_same_seed_bit_identical_episodes():
    def rollout(seed):
        env = gym.make("TownGym/Town05-v0")
        obs, info = env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        trace = [info["route"], obs.tobytes()]
        for _ in range(400):
            obs, r, term, trunc, info = env.step(int(rng.integers(147)))
            trace.append((obs.tobytes(), r, term, trunc, info["termination"]))
            if term or trunc:
                obs, info = env.reset()
                trace.append((info["route"], obs.tobytes()))
        return trace

    assert rollout(7) == rollout(7)
    assert rollout(7) != rollout(8)


def test_source_env_never_runs_a_held_out_town():
    env = gym.make("TownGym/SourceTowns-v0")
    env.reset(seed=0)
    for town in ("Town03", "Town04"):
        with pytest.raises(ValueError, match="not in this env's town pool"):
            env.reset(options={"town": town})
    seen = {env.reset()[1]["town"] for _ in range(30)}
    assert seen == {"Town05", "Town06"}


def test_render_rgb_array_and_observation_registry():
    from town_gym.views.observations import OBSERVATION_TYPES

    assert set(OBSERVATION_TYPES) >= {"state", "camera", "birdview", "dict"}
    env = gym.make("TownGym/Town05-v0", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    env.close()


_ROLLOUT = """
import hashlib, numpy as np, gymnasium as gym, town_gym
h = hashlib.sha256()
env = gym.make("TownGym/Town05-v0")
obs, info = env.reset(seed=11)
rng = np.random.default_rng(11)
for _ in range(1500):
    obs, r, te, tr, info = env.step(int(rng.integers(147)))
    h.update(obs.tobytes()); h.update(np.float64(r).tobytes())
    if te or tr:
        obs, info = env.reset(); h.update(info["route"].encode())
print(h.hexdigest())
"""


def test_same_seed_identical_across_processes_and_hash_seeds():
    import os
    import subprocess
    import sys

    digests = set()
    for hash_seed in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": hash_seed}
        out = subprocess.run([sys.executable, "-c", _ROLLOUT], env=env, capture_output=True, text=True,
                             check=True)
        digests.add(out.stdout.strip())
    assert len(digests) == 1


@pytest.mark.parametrize("module", ["town_gym.env", "town_gym.vehicle.actions", "town_gym.vehicle.follower"])
def test_docstring_examples_run(module):
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(module))
    assert result.failed == 0 and result.attempted > 0
