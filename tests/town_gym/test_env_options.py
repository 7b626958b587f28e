"""The env options a Gymnasium/SB3 user reaches for: state units, reward scale, continuous actions,
episode metrics under Gymnasium's TimeLimit, pickling after render."""

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

import town_gym  # noqa: F401  (registers the ids)
from town_gym.config import make_config
from town_gym.env import TownDrivingEnv
from town_gym.vehicle.actions import ACTION_TABLE, index_to_control
from town_gym.views.state_observation import (
    NEIGHBOUR_FIELDS,
    NEIGHBOUR_SCALES,
    STATE_FIELDS,
    STATE_SCALES,
    StateObservation,
)

STRAIGHT_THROTTLE = 3 * 21 + 16  # steer 0, throttle 0.6


def _drive(env, actions, seed=0, route="R0"):
    obs, _ = env.reset(seed=seed, options={"route": route})
    out, rewards, infos = [obs], [], []
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append(obs)
        rewards.append(r)
        infos.append(info)
        if term or trunc:
            break
    return np.array(out), np.array(rewards), infos


def test_every_state_entry_has_a_scale():
    assert len(STATE_SCALES) == len(STATE_FIELDS) and all(s > 0 for s in STATE_SCALES)
    assert len(NEIGHBOUR_SCALES) == len(NEIGHBOUR_FIELDS) and all(s > 0 for s in NEIGHBOUR_SCALES)


@pytest.mark.parametrize("traffic", [0.0, 20.0])
def test_scaled_state_is_the_raw_state_over_its_scales(traffic):
    kw = dict(towns="Town05", observation="state", traffic_density=traffic)
    scaled_env, raw_env = TownDrivingEnv(**kw), TownDrivingEnv(state_units="raw", **kw)
    assert make_config().state_units == "scaled"  # the default
    actions = [STRAIGHT_THROTTLE] * 60
    scaled, _, _ = _drive(scaled_env, actions)
    raw, _, _ = _drive(raw_env, actions)
    scales = np.array(STATE_SCALES + (NEIGHBOUR_SCALES if traffic else ()), dtype=np.float32)
    np.testing.assert_allclose(scaled, raw / scales, rtol=1e-6, atol=1e-6)
    box = scaled_env.observation_space
    np.testing.assert_allclose(box.low, raw_env.observation_space.low / scales, rtol=1e-6)
    np.testing.assert_allclose(box.high, raw_env.observation_space.high / scales, rtol=1e-6)
    assert all(box.contains(o) for o in scaled)


def test_scaled_state_stays_about_unit_range_while_driving_the_routes():
    from town_gym.vehicle.follower import RouteFollower

    follower = RouteFollower()
    curvature = [i for i, f in enumerate(STATE_FIELDS) if f[0].startswith("curvature")]
    for units in ("scaled", "raw"):
        env = TownDrivingEnv(towns=("Town05", "Town06"), observation="state", state_units=units)
        seen = []
        for seed in range(4):
            obs, _ = env.reset(seed=seed)
            follower.reset()
            for _ in range(600):
                seen.append(np.abs(obs))
                obs, _, term, trunc, _ = env.step(follower.act(env))
                if term or trunc:
                    break
        seen = np.array(seen)
        if units == "raw":
            assert seen.max() > 50.0  # raw units: distances to the goal in metres
            continue
        others = [k for k in range(len(STATE_FIELDS)) if k not in curvature]
        peak = seen[:, others].max(0)
        assert peak.max() <= 3.0, STATE_FIELDS[others[int(peak.argmax())]][0]
        assert np.median(seen[:, others], axis=0).max() <= 1.0
        assert seen[:, curvature].max() <= 5.0  # CARLA's tightest junction corners: a 2 m radius


def test_bad_state_units_and_reward_scale_are_one_line_errors():
    with pytest.raises(ValueError, match=r"state_units must be one of \['scaled', 'raw'\], got 'metres'"):
        make_config(state_units="metres")
    with pytest.raises(ValueError, match="reward_scale must be a positive number"):
        make_config(reward_scale=0.0)
    with pytest.raises(ValueError, match=r"action must be one of \['discrete', 'continuous'\]"):
        make_config(action="box")
    with pytest.raises(ValueError, match="state_units"):
        StateObservation(make_config().__class__(state_units="x"))  # the dataclass checks it itself


def test_reward_scale_scales_reward_and_terms_but_not_the_paper_units_in_info():
    actions = [STRAIGHT_THROTTLE] * 40 + [0] * 300  # hard left at the end: an off-road ending
    env1, env2 = TownDrivingEnv(observation="state"), TownDrivingEnv(observation="state", reward_scale=0.01)
    _, r1, i1 = _drive(env1, actions)
    _, r2, i2 = _drive(env2, actions)
    np.testing.assert_allclose(r2, 0.01 * r1, rtol=1e-9, atol=1e-12)
    for info, r in zip(i2, r2, strict=True):
        assert sum(info["reward_terms"].values()) == pytest.approx(r, abs=1e-12)
    assert i1[-1]["episode_metrics"]["return"] == pytest.approx(i2[-1]["episode_metrics"]["return"])
    assert i1[-1]["episode_metrics"]["return"] == pytest.approx(float(r1.sum()))
    assert i1[5]["progress"] == i2[5]["progress"]


def test_continuous_actions_drive_the_same_dynamics_as_the_table():
    disc = TownDrivingEnv(observation="state")
    cont = TownDrivingEnv(observation="state", action="continuous")
    assert disc.action_space == gym.spaces.Discrete(147)
    assert cont.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    rng = np.random.default_rng(0)
    idx = rng.integers(0, 147, size=80)
    vec = [np.array([s, t - b]) for s, t, b in (ACTION_TABLE[i] for i in idx)]  # float64: the exact bins
    od, rd, _ = _drive(disc, idx)
    oc, rc, _ = _drive(cont, vec)
    np.testing.assert_allclose(oc, od, atol=1e-6)
    np.testing.assert_allclose(rc, rd, atol=1e-5)
    assert cont.last_control == pytest.approx(index_to_control(int(idx[len(rc) - 1])))


def test_continuous_actions_are_clipped_and_checked():
    env = TownDrivingEnv(observation="state", action="continuous")
    env.reset(seed=0)
    env.step(np.array([3.0, -7.0]))
    assert env.last_control == (1.0, 0.0, 1.0)  # full left steer, full brake
    env.step([0.5, 0.25])  # a list works too
    assert env.last_control == (0.5, 0.25, 0.0)
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0]))


def test_continuous_env_passes_both_checkers():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make("TownGym/Town05-v0", observation="state", action="continuous")
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=True)


def test_episode_metrics_come_with_a_time_limit_truncation():
    env = gym.make("TownGym/Town05-v0", observation="state", max_episode_steps=120)
    env.reset(seed=0, options={"route": "R0"})
    for t in range(1, 200):
        _, _, term, trunc, info = env.step(STRAIGHT_THROTTLE if t < 30 else 3 * 21 + 10)  # then brake
        if term or trunc:
            break
    assert (t, term, trunc) == (120, False, True)
    assert info["termination"] == "timeout"
    m = info["episode_metrics"]
    assert m["steps"] == 120 and m["termination"] == "timeout" and not m["success"]
    assert m["town"] == "Town05" and m["route"] == "R0"
    # an episode the env ends itself keeps its own metrics and mode
    env = gym.make("TownGym/Town05-v0", observation="state")
    env.reset(seed=0, options={"route": "R0"})
    for _ in range(2000):
        _, _, term, trunc, info = env.step(0)  # hard left, full brake: stays at rest until low speed
        if term or trunc:
            break
    assert info["termination"] == info["episode_metrics"]["termination"] != "timeout"


def test_pickle_and_deepcopy_after_render():
    env = gym.make("TownGym/Town05-v0", observation="state", render_mode="rgb_array")
    env.reset(seed=0, options={"route": "R1"})
    env.step(STRAIGHT_THROTTLE)
    frame = env.render()
    for clone in (copy.deepcopy(env), pickle.loads(pickle.dumps(env))):
        np.testing.assert_array_equal(clone.render(), frame)  # its renderer is rebuilt on the next call
        a = clone.step(STRAIGHT_THROTTLE)
        b = copy.deepcopy(env).step(STRAIGHT_THROTTLE)
        np.testing.assert_array_equal(a[0], b[0])
    assert env.unwrapped._renderer is not None  # the original keeps its renderer


@pytest.mark.parametrize("observation", ["state", "camera"])
def test_action_repeat_holds_the_action_and_sums_what_happened(observation):
    kw = dict(towns="Town05", observation=observation, camera={"width": 32, "height": 32})
    one, four = TownDrivingEnv(**kw), TownDrivingEnv(action_repeat=4, **kw)
    assert make_config().action_repeat == 1  # the paper's 20 Hz by default
    assert (one.metadata["render_fps"], four.metadata["render_fps"]) == (20, 5)  # videos stay real time
    actions = [STRAIGHT_THROTTLE] * 12 + [3 * 21 + 2] * 8  # throttle, then brake
    obs1, rew1, info1 = _drive(one, actions)
    obs4, rew4, info4 = _drive(four, actions[::4])
    assert len(rew4) == 5 and info4[-1]["step"] == 20
    np.testing.assert_array_equal(obs4, obs1[::4])  # the observation after the last held step
    np.testing.assert_allclose(rew4, rew1.reshape(5, 4).sum(axis=1), rtol=1e-9, atol=1e-9)
    for k in range(5):
        held = info1[4 * k:4 * k + 4]
        for key in ("delta_progress", "n_invasions", "n_collisions"):
            assert info4[k][key] == pytest.approx(sum(i[key] for i in held))
        for key, v in info4[k]["reward_terms"].items():
            assert v == pytest.approx(sum(i["reward_terms"][key] for i in held))
        assert info4[k]["speed_kmh"] == held[-1]["speed_kmh"] and info4[k]["progress"] == held[-1]["progress"]


def test_action_repeat_stops_at_the_step_that_ends_the_episode():
    env = TownDrivingEnv(towns="Town05", observation="state", action_repeat=7, max_steps=10)
    env.reset(seed=0, options={"route": "R0"})
    _, _, term, trunc, info = env.step(STRAIGHT_THROTTLE)
    assert not (term or trunc) and info["step"] == 7
    _, _, term, trunc, info = env.step(STRAIGHT_THROTTLE)
    assert trunc and info["step"] == 10 and info["termination"] == "timeout"
    assert info["episode_metrics"]["steps"] == 10


@pytest.mark.parametrize("bad", [0, 21, 2.0, True, "4"])
def test_action_repeat_must_be_a_small_int(bad):
    with pytest.raises(ValueError, match="action_repeat must be an int in \\[1, 20\\].*got"):
        make_config(action_repeat=bad)
