"""Environment behaviour on a constructed town (a straight two-way road), independent of the real layouts."""
import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest
from straight_road import straight_road_network  # tests/town_gym/straight_road.py

import town_gym  # noqa: F401  (registers the ids)
from town_gym import env as env_module
from town_gym.config import EnvConfig, make_config
from town_gym.road.town import Route, Structure, Town
from town_gym.task.termination import low_speed_steps
from town_gym.vehicle.actions import control_to_index
from town_gym.vehicle.follower import RouteFollower

FULL_BRAKE = control_to_index(0.0, 0.0, 1.0)
COAST = control_to_index(0.0, 0.0, 0.0)


def _route(town, name, y_path, x0, x1, start=None):
    xs = np.arange(x0, x1 + 1e-9, 0.5)
    path = np.c_[xs, np.full_like(xs, y_path)]
    s = xs - x0
    start = start if start is not None else (x0, y_path, 0.0)
    return Route(name=name, town=town, lanes=(("a", "b", 1),), start=start, goal=(float(x1), y_path),
                 path=path, s=s, heading=np.zeros_like(xs), tags=("straight",))


def make_town(name):
    """A 300 m east-west road at y in [-7, 7]: eastbound lanes (a,b,0) y=-1.75 and (a,b,1) y=-5.25,
    westbound (b,a,0) y=1.75 and (b,a,1) y=5.25; the lanes (b,c,0) and (b,c,1) continue (a,b,1) and
    (a,b,0) east in sequence;
    a building blocks lane (a,b,1) at x in [200, 210]."""
    net = straight_road_network()
    footprint = np.array([[200.0, -7.0], [210.0, -7.0], [210.0, -3.5], [200.0, -3.5]])
    building = Structure("building", footprint, 10.0)
    town = Town(name, {"Town05": 0, "Town06": 1}.get(name), net, [], [], [building], [], [])
    y = -5.25
    town.routes.update({
        "R0": _route(name, "R0", y, 10.0, 150.0),                   # plain drive to a goal
        "R1": _route(name, "R1", y, 150.0, 260.0),                  # through the building
        "R2": _route(name, "R2", -1.75, 10.0, 100.0, start=(10.0, -5.25, 0.0)),  # goal 3.5 m to the side
        "R3": _route(name, "R3", 1.75, 10.0, 150.0, start=(10.0, 1.75, 0.0)),  # eastbound on westbound
        "R4": _route(name, "R4", y, 250.0, 380.0),                  # across the lane sequence a-b -> b-c
        "R5": _route(name, "R5", y, 10.0, 150.0),
    })
    return town


@pytest.fixture
def towns(monkeypatch):
    cache = {}

    def fake_get_town(name):
        if name not in cache:
            cache[name] = make_town(name)
        return cache[name]

    monkeypatch.setattr(env_module, "_get_town", fake_get_town)
    return cache


def make(**kw):
    kw.setdefault("observation", "state")  # these tests read the privileged state vector
    return env_module.TownDrivingEnv(**kw)


def run(env, policy, max_steps=5000):
    infos, rewards = [], []
    for _ in range(max_steps):
        obs, r, term, trunc, info = env.step(policy(env))
        infos.append(info)
        rewards.append(r)
        assert env.observation_space.contains(obs)
        if term or trunc:
            return infos, rewards, term, trunc
    raise AssertionError("episode did not end")


def follower_policy():
    f = RouteFollower()
    return lambda env: f.act(env)


def test_follower_reaches_goal(towns):
    env = make()
    env.reset(seed=0, options={"route": "R0"})
    infos, rewards, term, trunc = run(env, follower_policy())
    last = infos[-1]
    assert term and not trunc and last["termination"] == "goal"
    ep = last["episode_metrics"]
    assert ep["success"] and ep["collisions"] == 0 and ep["lane_invasions"] == 0
    assert ep["distance_m"] == pytest.approx(138.0, abs=2.0)
    assert ep["mean_off_center_m"] < 0.05
    assert 14.0 < ep["mean_speed_kmh"] < 19.0
    assert ep["return"] == pytest.approx(sum(rewards))
    assert last["reward_terms"]["goal"] == 200.0
    assert all(i["termination"] is None for i in infos[:-1])
    assert all(i["reward_terms"]["goal"] == 0.0 for i in infos[:-1])
    for i, r in zip(infos, rewards, strict=True):
        assert sum(i["reward_terms"].values()) == pytest.approx(r)
        t = i["reward_terms"]
        assert t["progress"] == pytest.approx(50 * min(max(i["delta_progress"], -0.5), 0.5))
        assert t["lateral"] == pytest.approx(-10 * min(i["d_lat"], 1.5) ** 2)
        assert t["heading"] == pytest.approx(-50 * min(i["e_head"], 0.5) ** 2)
        assert i["e_head"] == pytest.approx(abs(i["heading_error"]) / math.pi)
        assert t["speed_tracking"] == pytest.approx(-abs(i["v_par"] - 5.0))
        assert t["lateral_speed"] == pytest.approx(-2 * abs(i["v_perp"]))
        assert i["speed_kmh"] == pytest.approx(3.6 * math.hypot(i["v_par"], i["v_perp"]))


def test_full_brake_from_rest_ends_by_low_speed_at_step_200(towns):
    env = make()
    env.reset(seed=0, options={"route": "R0"})
    infos, rewards, term, trunc = run(env, lambda e: FULL_BRAKE)
    assert len(infos) == 200 and term and not trunc
    assert infos[-1]["termination"] == "low_speed"
    assert [i["reward_terms"]["slow"] for i in infos[:-1]] == [-2.0] * 199
    assert infos[-1]["reward_terms"]["slow"] == -50.0
    assert [i["n_slow"] for i in infos] == list(range(1, 201))
    assert infos[-1]["episode_metrics"]["distance_m"] == 0.0


@pytest.mark.parametrize(("dt", "steps"), [(0.03, 333), (0.05, 200), (0.07, 143)])
def test_low_speed_termination_and_its_reward_agree_at_any_dt(towns, dt, steps):
    # one window for both: 10 s rounded to the nearest step (10 / 0.03 = 333.3 -> 333)
    assert low_speed_steps(dt) == steps
    env = make(dt=dt)
    env.reset(seed=0, options={"route": "R0"})
    infos, _, term, trunc = run(env, lambda e: FULL_BRAKE)
    assert len(infos) == steps and term and not trunc
    assert infos[-1]["termination"] == "low_speed"
    assert [i["reward_terms"]["slow"] for i in infos] == [-2.0] * (steps - 1) + [-50.0]


def test_collision_with_building(towns):
    env = make()
    env.reset(seed=0, options={"route": "R1"})
    infos, _, term, _ = run(env, follower_policy())
    assert infos[-1]["termination"] == "collision" and term
    assert infos[-1]["n_collisions"] == 1 and infos[-1]["reward_terms"]["collision"] == -500.0
    assert env.ego.x + env.ego.length / 2 == pytest.approx(200.0, abs=0.5)
    assert infos[-1]["episode_metrics"]["collisions"] == 1


def test_overshoot_when_passing_the_goal_to_the_side(towns):
    env = make()
    env.reset(seed=0, options={"route": "R2"})
    straight = control_to_index(0.0, 0.3, 0.0)
    infos, _, term, _ = run(env, lambda e: straight)
    assert infos[-1]["termination"] == "overshoot" and term
    assert infos[-1]["progress"] > 90.0 + 2.0 and infos[-2]["progress"] <= 92.0
    assert min(i["goal_distance"] for i in infos) > 2.0


def test_wrong_lane_after_grace_and_three_seconds(towns):
    env = make()
    env.reset(seed=0, options={"route": "R3"})
    infos, rewards, term, _ = run(env, follower_policy())
    assert all(i["wrong_lane"] for i in infos)
    assert all(i["reward_terms"]["wrong_lane"] == -20.0 for i in infos)  # the reward has no grace
    assert len(infos) == 20 + 60 and infos[-1]["termination"] == "wrong_lane" and term


def test_off_road_after_grace_and_one_second(towns):
    env = make()
    env.reset(seed=0, options={"route": "R0"})
    hard_right = control_to_index(-0.5, 0.5, 0.0)
    infos, _, term, _ = run(env, lambda e: hard_right)
    first = next(k for k, i in enumerate(infos) if i["off_road"])
    mode = infos[-1]["termination"]
    assert mode == "off_road" and term
    # continuous off-road from `first` (1-based step first + 1); the timer counts after step 20
    assert len(infos) == max(first + 1, 21) + 19
    assert infos[first]["reward_terms"]["off_road"] == -20.0


def test_lane_sequence_is_not_an_invasion(towns):
    env = make()
    env.reset(seed=0, options={"route": "R4"})
    infos, _, _, _ = run(env, follower_policy())
    assert infos[-1]["termination"] == "goal"
    assert sum(i["n_invasions"] for i in infos) == 0


def test_reset_options_validation(towns):
    env = make(towns=("Town05", "Town06"))
    with pytest.raises(ValueError, match="valid options"):
        env.reset(options={"twon": "Town05"})
    with pytest.raises(ValueError, match="not in this env's town pool"):
        env.reset(options={"town": "Town03"})
    with pytest.raises(ValueError, match="valid routes"):
        env.reset(options={"town": "Town05", "route": "R9"})
    obs, info = env.reset(options={"town": "Town06", "route": "R2"})
    assert (info["town"], info["route"], info["domain_label"]) == ("Town06", "R2", 1)


def test_config_validation():
    with pytest.raises(ValueError, match="valid keys"):
        make(max_step=10)
    with pytest.raises(ValueError, match="valid towns"):
        make(towns="Town07")
    with pytest.raises(ValueError, match="available observations"):
        make(observation="lidar")
    with pytest.raises(ValueError, match="valid keys"):
        make(ego={"wheel_base": 3.0})


def test_an_old_config_with_traffic_false_loads_as_the_no_op_it_was():
    """``traffic`` was a field that accepted only false values (other vehicles are ``traffic_density``).

    A run's ``config.yaml`` or a script written then still builds its env, the same one as without
    the key; ``traffic=True`` is a one-line error that says where traffic is set now.
    """
    assert "traffic" not in {f.name for f in dataclasses.fields(EnvConfig)}
    assert make_config(traffic=False, towns="Town03") == make_config(towns="Town03")
    old = gym.make("TownGym/Town05-v0", traffic=False, observation="state")
    new = gym.make("TownGym/Town05-v0", observation="state")
    assert old.unwrapped.config == new.unwrapped.config
    assert np.array_equal(old.reset(seed=2)[0], new.reset(seed=2)[0])
    with pytest.raises(ValueError) as err:
        make(traffic=True)
    msg = str(err.value)
    assert "\n" not in msg and "traffic=True" in msg and "traffic_density" in msg


def test_step_before_reset_and_after_end(towns):
    env = make()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    env.reset(options={"route": "R0"})
    for bad in (147, -1, 2.5, np.array([1, 2])):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
    run(env, lambda e: FULL_BRAKE)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)


def test_max_steps_truncates_with_timeout(towns):
    env = make(max_steps=50)
    env.reset(options={"route": "R0"})
    infos, _, term, trunc = run(env, lambda e: COAST)
    assert len(infos) == 50 and trunc and not term and infos[-1]["termination"] == "timeout"
    ep = infos[-1]["episode_metrics"]
    assert ep["termination"] == "timeout" and not ep["success"]


def test_seeded_sampling_and_determinism(towns):
    def episode(seed):
        env = make(towns=("Town05", "Town06"))
        obs, info = env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        out = [(info["town"], info["route"]), obs.tobytes()]
        for _ in range(300):
            obs, r, term, trunc, info = env.step(int(rng.integers(147)))
            out.append((obs.tobytes(), r, term, trunc))
            if term or trunc:
                obs, info = env.reset()
                out.append((info["town"], info["route"], obs.tobytes()))
        return out

    assert episode(3) == episode(3)
    picks = set()
    env = make(towns=("Town05", "Town06"))
    env.reset(seed=1)
    for _ in range(60):
        _, info = env.reset()
        picks.add((info["town"], info["route"]))
    assert len(picks) >= 10  # uniform over 2 towns x 6 routes


def test_state_observation_matches_env(towns):
    env = make(state_units="raw")  # the raw units (the scaled default: test_env_options.py)
    obs, _ = env.reset(options={"route": "R0"})
    assert obs.dtype == np.float32 and obs.shape == env.observation_space.shape
    assert obs[0] == 0.0 and obs[1] == pytest.approx(0.0) and obs[3] == pytest.approx(1.0)
    assert obs[10] == pytest.approx(5.0) and obs[11] == pytest.approx(0.0, abs=1e-6)  # 5 m ahead
    assert obs[18] == pytest.approx(1.75) and obs[19] == pytest.approx(1.75)
    assert obs[22] == pytest.approx(140.0)


def test_registered_ids(towns):
    env = gym.make("TownGym/SourceTowns-v0")
    assert env.unwrapped.config.towns == ("Town05", "Town06")
    assert env.spec.max_episode_steps == 2000
    env = gym.make("TownGym/HeldOutTowns-v0", route="R1")
    _, info = env.reset(seed=0)
    assert info["town"] in ("Town03", "Town04") and info["route"] == "R1" and info["domain_label"] == -1


def test_render_mode_validation():
    with pytest.raises(ValueError, match="render_mode"):
        make(render_mode="window")
