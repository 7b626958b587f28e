"""Traffic and pedestrians (town_gym/road_users/): what a user relies on."""

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from town_gym.env import TownDrivingEnv
from town_gym.road.collision import boxes_overlap
from town_gym.road_users.lane_graph import lane_pose
from town_gym.road_users.traffic import SPAWN_RADIUS
from town_gym.towns import TOWN_NAMES, get_town
from town_gym.vehicle.actions import control_to_index
from town_gym.vehicle.follower import RouteFollower
from town_gym.views.state_observation import NEIGHBOUR_FIELDS, STATE_FIELDS, STATE_SCALES

# The default env's state observations, rewards and episode ends over _default_run, recorded on
# main (341e874) before traffic existed, on the built-in towns (then the default map). A change here
# means the protocol changed. (The camera frames are checked the same way in test_weather.py.)
DEFAULT_REFERENCE = Path(__file__).parent / "data" / "default_protocol_reference.npz"
DEFAULT_RUNS = [("Town05", "R0"), ("Town03", "R2")]


def _env(towns, **kwargs):
    """A state-observation env on built-in towns: these scenarios are laid out on their geometry."""
    return TownDrivingEnv(towns=towns, observation="state", map="builtin", **kwargs)


def _default_run(town, route, steps=400, seed=3, **kwargs):
    """Follower actions with every third one random: observations, rewards and episode ends (built-in map)."""
    env = _env((town,), **kwargs)
    obs, _ = env.reset(seed=seed, options={"route": route})
    seen, rewards, ends = [obs], [], []
    follower = RouteFollower()
    follower.reset()
    rng = np.random.default_rng(seed)
    for t in range(steps):
        a = follower.act(env) if t % 3 else int(rng.integers(147))
        obs, r, term, trunc, info = env.step(a)
        seen.append(obs)
        rewards.append(r)
        ends.append([term, trunc, info["termination"] or "", info["n_collisions"], info["n_invasions"]])
        if term or trunc:
            obs, info = env.reset(seed=seed + t, options={"route": route})
            follower.reset()
            seen.append(obs)
    return np.stack(seen), np.array(rewards, np.float64), ends


@pytest.mark.parametrize("town,route", DEFAULT_RUNS)
def test_default_protocol_is_identical_to_before_traffic(town, route):
    ref = np.load(DEFAULT_REFERENCE)
    obs, rewards, ends = _default_run(town, route)
    assert ends == json.loads(str(ref["ends"]))[f"{town}_{route}"]  # every termination on its step
    # bit-identical on the development machine; the tolerances leave room for another CPU's
    # rounding in the compiled kernels (and the one angle-wrap helper since moved rewards by ~1e-14)
    # the reference holds the state in the raw units it had then; the default now scales each entry
    scaled_ref = ref[f"{town}_{route}_obs"] / np.array(STATE_SCALES, np.float32)
    np.testing.assert_allclose(obs, scaled_ref, rtol=1e-6, atol=1e-5)
    np.testing.assert_allclose(rewards, ref[f"{town}_{route}_reward"], rtol=0, atol=1e-9)


def test_traffic_off_builds_nothing_and_keeps_the_state_space():
    env = TownDrivingEnv(observation="state")
    assert env.traffic is None
    assert env.observation_space.shape == (len(STATE_FIELDS),)
    env = TownDrivingEnv(observation="state", traffic_density=10)
    assert env.observation_space.shape == (len(STATE_FIELDS) + len(NEIGHBOUR_FIELDS),)
    obs, _ = env.reset(seed=0, options={"route": "R0"})
    assert env.observation_space.contains(obs)


@pytest.mark.parametrize("bad", [-1.0, 61.0, True, "10"])
def test_bad_density_is_a_clear_error(bad):
    with pytest.raises(ValueError, match="traffic_density"):
        TownDrivingEnv(traffic_density=bad)


def test_lane_pose_matches_highway_env():
    town = get_town("Town03")
    from town_gym.road_users.lane_graph import TownRoads

    roads = TownRoads(town)
    for lid in town.lane_ids[::7]:
        lane = town.lane(lid)
        for s in (0.0, 0.4 * lane.length, lane.length):
            for lat in (-1.0, 0.0, 1.5):
                x, y, h = lane_pose(roads.geom[lid], s, lat)
                p = lane.position(s, lat)
                assert math.hypot(x - p[0], y - p[1]) < 1e-9
                assert abs(math.remainder(h - lane.heading_at(s), 2 * math.pi)) < 1e-9


@pytest.mark.parametrize("town", ["Town03", "Town05"])
def test_the_junction_cell_map_covers_every_junction_lane(town):
    """The ego's front is looked up on the lanes only in marked cells: wherever the lane index finds
    a junction lane (on and just beyond each junction lane's edges), the cell must be marked."""
    from town_gym.road_users.lane_graph import JUNCTION_CELL, TownRoads, cell_key

    t = get_town(town)
    roads = TownRoads(t)
    rng = np.random.default_rng(0)
    hits = 0
    for lid in sorted(roads.junction):
        lane = t.lane(lid)
        hw = 0.5 * float(lane.width_at(0.0))
        points = zip(rng.uniform(0.0, lane.length, 40), rng.uniform(-hw - 0.3, hw + 0.3, 40), strict=True)
        for s, lat in points:
            x, y, _ = lane_pose(roads.geom[lid], s, lat)
            if any(m in roads.junction for m in t.lanes_at(x, y)):
                hits += 1
                key = cell_key(math.floor(x / JUNCTION_CELL), math.floor(y / JUNCTION_CELL))
                assert key in roads.junction_cells, (lid, s, lat)
    assert hits > 1000


def test_traffic_follows_idm_exactly_behind_a_leader():
    """A vehicle told to stop (desired speed 0) behind a slower one accelerates by IDM to the bit."""
    from town_gym.road_users.traffic import MAX_DECEL, VEHICLE_LENGTH
    from town_gym.vehicle.behavior import JAM_GAP, idm_acceleration

    town, route, s0 = _straight_start()
    env = _env((town,), traffic_density=0.01)
    env.reset(seed=0, options={"route": route})
    lane = env.route.lanes[0]
    back = env.traffic.add_vehicle(lane, s0 + 40.0, 6.0, 0.0)
    front = env.traffic.add_vehicle(lane, s0 + 40.0 + VEHICLE_LENGTH + JAM_GAP + 9.0, 3.0, 3.0)
    gap = front.s - back.s - VEHICLE_LENGTH
    a = max(-MAX_DECEL, idm_acceleration(6.0, 0.0, gap, 3.0))
    env.traffic.step(env.ego, env.dt)
    assert back.speed == max(0.0, 6.0 + a * env.dt)
    assert back.s == s0 + 40.0 + 0.5 * (6.0 + back.speed) * env.dt


def _straight_start():
    """A town and route whose first lane runs on for 70 m or more, and the remaining length."""
    for name in TOWN_NAMES:
        town = get_town(name)
        for route in sorted(town.routes):
            r = town.routes[route]
            lane = town.lane(r.lanes[0])
            s0, _ = lane.local_coordinates(np.array(r.start[:2]))
            if lane.length - s0 > 70.0 and lane.heading_at(s0) == lane.heading_at(lane.length):
                return name, route, float(s0)
    raise AssertionError("no route starts on a long straight lane")


def _braking_scenario(ego_brakes: bool):
    town, route, s0 = _straight_start()
    env = _env((town,), traffic_density=0.01)  # no spawns near
    env.reset(seed=0, options={"route": route})
    assert not env.traffic.vehicles
    lead = env.traffic.add_vehicle(env.route.lanes[0], s0 + 20.0, 5.0, 5.0)

    def brake_lead(t):
        if t == 120:
            lead.v0 = 0.0  # it brakes to a stop

    return _drive(env, ego_brakes, 400, brake_lead)


def _drive(env, ego_brakes: bool, steps: int, before_step=None):
    """Follow the route, braking for road users or (``ego_brakes=False``) at a fixed throttle."""
    follower = RouteFollower()
    follower.reset()
    for t in range(steps):
        if before_step is not None:
            before_step(t)
        if ego_brakes:
            a = follower.act(env)
        else:
            steer, _ = follower.control(env)
            a = control_to_index(steer, 0.6, 0.0)
        _, _, term, trunc, info = env.step(a)
        if term or trunc:
            return info
    return info


def test_a_vehicle_ahead_that_brakes_is_hit_if_the_ego_does_not_brake():
    info = _braking_scenario(ego_brakes=False)
    assert info["termination"] == "collision"
    assert info["n_collisions"] == 1


def test_the_follower_brakes_behind_a_vehicle_that_brakes():
    info = _braking_scenario(ego_brakes=True)
    assert info["termination"] in (None, "low_speed")  # stopped behind it, never into it
    assert info["n_collisions"] == 0


@pytest.mark.parametrize("town", TOWN_NAMES)
def test_vehicles_never_overlap_each_other(town):
    env = _env((town,), traffic_density=20, pedestrians=20)
    env.reset(seed=1, options={"route": "R2"})
    traffic = env.traffic
    follower = RouteFollower()
    follower.reset()
    seen = 0
    for _ in range(500):
        _, _, term, trunc, _ = env.step(follower.act(env))
        if term or trunc:
            env.reset(seed=seen + 2, options={"route": "R2"})
            follower.reset()
        vs = traffic.vehicles
        seen += len(vs)
        for a, b in itertools.combinations(vs, 2):
            if abs(a.x - b.x) < 6 and abs(a.y - b.y) < 6 and traffic.interacts(a.lane, b):
                assert not boxes_overlap(a, b), (a.id, a.lane, a.s, b.id, b.lane, b.s)
    assert seen > 500 * 5  # there was traffic to test


@pytest.mark.parametrize("density", [5.0, 20.0])
def test_spawn_density_matches_the_setting(density):
    ratios = []
    for town in TOWN_NAMES:
        env = _env((town,), traffic_density=density)
        for seed, route in enumerate(("R0", "R3")):
            env.reset(seed=seed, options={"route": route})
            tr, ego = env.traffic, env.ego
            km = tr.lane_km_near(ego.x, ego.y)
            n = sum(math.hypot(v.x - ego.x, v.y - ego.y) <= SPAWN_RADIUS for v in tr.vehicles)
            ratios.append(n / (density * km))
    assert abs(np.mean(ratios) - 1.0) < 0.1, ratios


def test_density_holds_while_driving():
    env = _env(("Town05",), traffic_density=10)
    env.reset(seed=4, options={"route": "R3"})
    follower = RouteFollower()
    follower.reset()
    ratios = []
    for t in range(400):
        _, _, term, trunc, _ = env.step(follower.act(env))
        if t % 20 == 19:
            tr, ego = env.traffic, env.ego
            n = sum(math.hypot(v.x - ego.x, v.y - ego.y) <= SPAWN_RADIUS for v in tr.vehicles)
            ratios.append(n / (10 * tr.lane_km_near(ego.x, ego.y)))
        if term or trunc:
            break
    assert 0.8 < np.mean(ratios) < 1.4, ratios


def _walker_scenario(ego_brakes: bool):
    town, route, s0 = _straight_start()
    env = _env((town,), pedestrians=0.01)
    env.reset(seed=0, options={"route": route})
    lane = env.town.lane(env.route.lanes[0])
    p = lane.position(s0 + 15.0, 0.0)
    env.traffic.crowd.add_walker(float(p[0]), float(p[1]), float(lane.heading_at(s0)) + math.pi / 2)
    return _drive(env, ego_brakes, 300)


def test_pedestrians_collide_with_the_ego():
    info = _walker_scenario(ego_brakes=False)
    assert info["termination"] == "collision"


def test_the_follower_stops_for_a_pedestrian():
    info = _walker_scenario(ego_brakes=True)
    assert info["n_collisions"] == 0
    assert info["termination"] in (None, "low_speed")


def test_pedestrians_walk_and_cross():
    env = _env(("Town03",), pedestrians=40)
    env.reset(seed=2, options={"route": "R0"})
    crowd = env.traffic.crowd
    assert crowd.walkers
    modes = set()
    start = {w.id: (w.x, w.y) for w in crowd.walkers}
    for _ in range(1500):
        env.traffic.step(env.ego, env.dt)
        modes.update(w.mode for w in crowd.walkers)
    assert "cross" in modes
    moved = [math.hypot(w.x - start[w.id][0], w.y - start[w.id][1]) for w in crowd.walkers if w.id in start]
    assert moved and max(moved) > 5.0


def test_overpass_lanes_are_on_other_levels():
    from town_gym.road_users.lane_graph import TownRoads

    roads = TownRoads(get_town("Town04"))
    assert roads.other_level  # the figure-8's overpass
    for a, others in roads.other_level.items():
        for b in others:
            assert a in roads.other_level[b]


def _follow_to_the_end(env, route):
    """Drive ``route`` with the route follower until the episode ends; the last step's info."""
    env.reset(seed=0, options={"route": route})
    follower = RouteFollower()
    follower.reset()
    while True:
        _, _, term, trunc, info = env.step(follower.act(env))
        if term or trunc:
            return info


@pytest.mark.parametrize("town,route", [("Town05", "R3"), ("Town06", "R1"), ("Town03", "R2")])
def test_follower_finishes_routes_with_traffic(town, route):
    env = _env((town,), traffic_density=10, pedestrians=20)
    info = _follow_to_the_end(env, route)
    assert info["termination"] == "goal"
    assert info["episode_metrics"]["collisions"] == 0


@pytest.mark.slow
def test_follower_drives_all_routes_with_traffic_without_collision():
    """All 24 routes at the middle density: never a collision; a route not finished ends only by
    the paper's low-speed rule (the follower waited more than 10 s at a busy junction)."""
    done = 0
    for town in TOWN_NAMES:
        env = _env((town,), traffic_density=10, pedestrians=20)
        for route in sorted(get_town(town).routes):
            info = _follow_to_the_end(env, route)
            assert info["episode_metrics"]["collisions"] == 0, (town, route)
            assert info["termination"] in ("goal", "low_speed"), (town, route, info["termination"])
            done += info["termination"] == "goal"
    assert done >= 22


def test_traffic_is_seeded():
    """The same seed gives the same episode, traffic and pedestrians included, in a fresh env or not."""
    def run(env):
        obs, _ = env.reset(seed=7, options={"route": "R1"})
        follower = RouteFollower()
        follower.reset()
        out = [obs]
        for _ in range(150):
            obs, r, term, trunc, _ = env.step(follower.act(env))
            out.append(obs)
            if term or trunc:
                break
        return np.stack(out)

    env = _env(("Town03",), traffic_density=10, pedestrians=20)
    first = run(env)
    assert np.array_equal(first, run(env))
    assert np.array_equal(first, run(_env(("Town03",), traffic_density=10, pedestrians=20)))
    assert first[:, len(STATE_FIELDS)].max() == 1.0  # a road user was in the first slot


@pytest.mark.parametrize("town", ["Town03", "Town05"])
def test_the_inline_leader_idm_and_pose_equal_the_helpers(town):
    """_drive writes _leader, _idm and _pose out for speed; with cross_check on it compares every
    vehicle's inline results with the calls', at every step of dense traffic through junctions.
    """
    env = _env((town,), traffic_density=25)
    env.reset(seed=5, options={"route": "R0"})
    env.traffic.cross_check = True
    follower = RouteFollower()
    follower.reset()
    moved = waited = 0
    for t in range(400):
        _, _, term, trunc, _ = env.step(follower.act(env))
        vs = env.traffic.vehicles
        moved += sum(v.speed > 1.0 for v in vs)
        waited += sum(bool(v.passage) and not v.granted for v in vs)
        if term or trunc:
            env.reset(seed=6 + t, options={"route": "R0"})
            env.traffic.cross_check = True
            follower.reset()
    assert moved > 400 * 5 and waited > 0  # vehicles drove, and some waited at a junction line
