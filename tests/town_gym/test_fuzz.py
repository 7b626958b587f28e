"""Fuzzing the public surface: every input either works or raises the error its documentation names.

- ``env.step(action)``: an integer index in ``[0, 147)`` (Python, numpy, shape ``()``/``(1,)``
  array) works; anything else raises ``ValueError`` (``town_gym.vehicle.actions.validate_action``).
- ``env.reset(options=...)``: ``None`` or a dict of ``town``/``route`` naming a pool town and one of
  its routes works; anything else raises ``ValueError``.
- ``gym.make(id, **kwargs)``: valid ``EnvConfig`` fields work; anything else raises ``ValueError``
  (``town_gym.config.make_config``).
- ``town-gym train --set KEY=VALUE``: resolves, or raises ``ConfigError`` / ``RegistryError``
  (both ``ValueError``), which the CLI prints as one line.
"""

import dataclasses
import os

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import town_gym  # noqa: F401  (registers the ids)
from cli import protocol, registry
from town_gym.vehicle.actions import N_ACTIONS
from town_gym.vehicle.dynamics import EgoParams
from town_gym.views.camera.config import CameraConfig

# The default run is short and derandomised (the same examples every time: no flaky CI); a longer
# hunt: HYPOTHESIS_PROFILE=fuzz pytest tests/town_gym/test_fuzz.py
_COMMON = {"deadline": None, "suppress_health_check": [HealthCheck.function_scoped_fixture], "database": None}
settings.register_profile("ci", max_examples=30, derandomize=True, **_COMMON)
settings.register_profile("fuzz", max_examples=400, **_COMMON)
FUZZ = settings(settings.get_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci")))

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**40), 2**40),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
)
values = st.recursive(
    scalars,
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=6,
)
actions = st.one_of(
    st.integers(-300, 300),
    st.integers(0, N_ACTIONS - 1).map(np.int64),
    st.integers(-5, N_ACTIONS + 5).map(lambda i: np.array([i], dtype=np.int32)),
    st.integers(0, N_ACTIONS - 1).map(lambda i: np.array(i, dtype=np.uint8 if i < 256 else np.int64)),
    st.lists(st.integers(0, N_ACTIONS - 1), min_size=2, max_size=3).map(np.array),
    st.floats(-200, 200).map(lambda x: np.array([x])),
    scalars,
)


@pytest.fixture(scope="module")
def env():
    e = gym.make("TownGym/Town05-v0", observation="state", max_steps=40)
    yield e
    e.close()


def _valid_action(a) -> bool:
    if isinstance(a, (bool, np.bool_)):
        return False
    if isinstance(a, np.ndarray):
        return (
            a.shape in ((), (1,))
            and np.issubdtype(a.dtype, np.integer)
            and 0 <= int(a.reshape(())) < N_ACTIONS
        )
    return isinstance(a, (int, np.integer)) and 0 <= int(a) < N_ACTIONS


@FUZZ
@given(seq=st.lists(actions, min_size=1, max_size=12))
def test_actions(env, seq):
    env.reset(seed=0, options={"route": "R1"})
    ended = False
    for a in seq:
        if ended:
            with pytest.raises(RuntimeError, match="reset"):
                env.step(0)
            env.reset(seed=1)
            ended = False
        if _valid_action(a):
            obs, reward, term, trunc, info = env.step(a)
            assert env.observation_space.contains(obs) and np.isfinite(reward)
            ended = term or trunc
        else:
            with pytest.raises(ValueError, match="action"):
                env.step(a)


options = st.one_of(
    st.none(),
    values,
    st.dictionaries(
        st.sampled_from(["town", "route", "seed", "Town"]),
        st.one_of(st.sampled_from(["Town05", "Town06", "Town03", "R0", "R5", "R6", "r1"]), scalars),
        max_size=2,
    ),
)


@FUZZ
@given(opts=options)
def test_reset_options(env, opts):
    valid = opts is None or (
        isinstance(opts, dict)
        and set(opts) <= {"town", "route"}
        and opts.get("town", "Town05") in ("Town05", None)
        and opts.get("route") in (None, "R0", "R1", "R2", "R3", "R4", "R5")
    )
    if valid:
        obs, info = env.reset(seed=0, options=opts)
        assert info["town"] == "Town05" and env.observation_space.contains(obs)
    else:
        with pytest.raises(ValueError):
            env.reset(seed=0, options=opts)


ENV_KEYS = [
    "towns",
    "route",
    "observation",
    "max_steps",
    "dt",
    "ego",
    "camera",
    "start_lateral_noise",
    "start_heading_noise",
    "tows",
]


def _fields_of(cls):
    """Dicts of a few of the dataclass's fields with fuzzed values (near-valid and wild)."""
    names = [f.name for f in dataclasses.fields(cls)]
    near = st.one_of(st.integers(-2, 300), st.floats(-10, 300), st.booleans(), st.text(max_size=3))
    return st.dictionaries(st.sampled_from(names), near, max_size=2)


env_kwargs = st.dictionaries(
    st.sampled_from(ENV_KEYS),
    st.one_of(
        values,
        st.sampled_from(
            ["Town05", ["Town05", "Town06"], "R2", "state", 0.05, 100, 0.3, "camera", ["Town03"]]
        ),
        _fields_of(EgoParams),
        _fields_of(CameraConfig),
    ),
    max_size=3,
)


@FUZZ
@given(kwargs=env_kwargs)
@example(kwargs={"towns": None})  # found by this test: a TypeError from make_config
@example(kwargs={"camera": {"width": "x"}})  # found by this test: a TypeError from CameraConfig
def test_env_kwargs(kwargs):
    kwargs = dict(kwargs)
    kwargs.setdefault("observation", "state")
    try:
        env = gym.make("TownGym/Town05-v0", **kwargs)
    except ValueError:
        return  # documented: make_config rejects the value with a message
    try:
        obs, _ = env.reset(seed=0, options={"town": env.unwrapped.config.towns[0]})
        assert env.observation_space.contains(obs)
        obs, *_ = env.step(0)
        assert env.observation_space.contains(obs)
    finally:
        env.close()


SET_KEYS = [
    "steps",
    "eval_every",
    "val_episodes",
    "n_envs",
    "torch_threads",
    "reward_scale",
    "keep_all_checkpoints",
    "algo.learning_rate",
    "algo.n_steps",
    "algo.batch_size",
    "algo.gamma",
    "algo.policy_kwargs",
    "algo.normalize_advantage",
    "algo.target_kl",
    "env.observation",
    "env.max_steps",
    "env.towns",
    "env.route",
    "env.start_heading_noise",
    "algo.nope",
    "bogus",
]
set_values = st.one_of(
    st.sampled_from(
        [
            "1",
            "0",
            "-1",
            "1.5",
            "1e-4",
            "true",
            "maybe",
            "null",
            "[1, 2]",
            "{a: 1}",
            "fast",
            "Town05",
            "Town03",
            "R1",
            "state",
            "[Town05]",
            "",
            "0.2",
            "64",
            "{net_arch: [8]}",
        ]
    ),
    st.text(max_size=10),
)


@FUZZ
@given(items=st.lists(st.tuples(st.sampled_from(SET_KEYS), set_values), min_size=1, max_size=2))
@example(items=[("env.towns", "1")])  # found by this test: a TypeError from the held-out check
@example(items=[("algo.learning_rate", "fast")])  # once reached SB3 and failed in its optimiser
@example(items=[("algo.n_steps", "1.5")])
@example(items=[("keep_all_checkpoints", "maybe")])  # was once recorded as true
def test_set_values(items):
    sets = [f"{k}={v}" for k, v in items]
    try:
        cfg = protocol.make_run_config("ppo", 2, "debug", sets=sets)
    except (protocol.ConfigError, registry.RegistryError, ValueError) as e:
        assert str(e).strip() and "\n" not in str(e).strip(), "the CLI prints one line"
        return
    keep = [v for k, v in items if k == "keep_all_checkpoints"]
    if keep:  # strict: only a YAML true or false resolves, and it is recorded as given
        assert cfg.keep_all_checkpoints is protocol.parse_value(keep[-1])
    # what resolves must build: the constructor gets values of the types it declares
    from stable_baselines3 import PPO

    from cli import environment

    env = environment.make_env(cfg.env_id, cfg.env, training=True)
    try:
        PPO(cfg.policy, env, seed=0, device="cpu", **dict(cfg.algo_kwargs))
    except (ValueError, AssertionError) as e:  # SB3 checks value ranges (n_steps > 1, ...) itself
        assert str(e).strip()  # with a message, which `train` prints as one line
    finally:
        env.close()
