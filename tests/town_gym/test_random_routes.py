"""Random routes: reachable over the lane links, within the route rules, seeded, drivable, not trivial."""

import math
from collections import deque

import gymnasium as gym
import numpy as np
import pytest
from test_route_difficulty import LIMIT_PCT, rd  # tests/town_gym is on the pytest path (pyproject)

import town_gym  # noqa: F401
from town_gym.config import make_config
from town_gym.routes import MAX_LENGTH, MIN_LENGTH, MIN_TURN_DEG, build_route, route_entry, route_turn_deg
from town_gym.routes.random_routes import RANDOM_ROUTE_NAME, RouteSampler
from town_gym.towns import TOWN_NAMES, get_town
from town_gym.vehicle.actions import N_ACTIONS, STEER_BINS, control_to_index
from town_gym.vehicle.follower import RouteFollower


@pytest.fixture(scope="module")
def samplers():
    return {t: RouteSampler(get_town(t)) for t in TOWN_NAMES}


def linked(town, a, b):
    """Independent reading of a lane link: b starts where a ends, at a's end node, heading on."""
    la, lb = town.lane(a), town.lane(b)
    gap = float(np.hypot(*(la.position(la.length, 0.0) - lb.position(0.0, 0.0))))
    step = float(lb.heading_at(0.0)) - float(la.heading_at(la.length))
    turn = abs((step + math.pi) % (2 * math.pi) - math.pi)
    return a[1] == b[0] and gap <= 0.1 and turn <= math.radians(5.0)


def closure(town, start):
    """Every lane reachable from the end of ``start`` (breadth-first over town.successors)."""
    seen, todo = set(), deque([start])
    while todo:
        lane = todo.popleft()
        for b in town.successors(lane):
            if b not in seen and linked(town, lane, b):
                seen.add(b)
                todo.append(b)
    return seen


@pytest.mark.parametrize("town_name", TOWN_NAMES)
def test_graph_search_finds_exactly_the_reachable_lanes(samplers, town_name):
    sampler = samplers[town_name]
    town = sampler.town
    rng = np.random.default_rng(1)
    for k in rng.choice(len(town.lane_ids), size=8, replace=False):
        start = town.lane_ids[int(k)]
        assert set(sampler.reach(start, 0.0)) == closure(town, start)
    dead = [lid for lid in town.lane_ids if not closure(town, lid)]
    for lid in dead:  # a lane into a map edge reaches nothing: no route leaves it
        assert sampler.reach(lid, 0.0) == {}
        other = next(b for b in town.lane_ids if b != lid)
        assert sampler.lane_path(lid, other) is None


@pytest.mark.parametrize("town_name", TOWN_NAMES)
def test_sampled_routes_are_connected_and_follow_the_route_rules(samplers, town_name):
    sampler = samplers[town_name]
    town = sampler.town
    rng = np.random.default_rng(7)
    for _ in range(15):
        route = sampler.sample(rng)
        assert route.name == RANDOM_ROUTE_NAME
        assert all(linked(town, a, b) for a, b in zip(route.lanes, route.lanes[1:], strict=False))
        assert route.lanes[0] not in town.junction_lanes and route.lanes[-1] not in town.junction_lanes
        assert MIN_LENGTH <= route.length <= MAX_LENGTH
        assert route_turn_deg(route) >= MIN_TURN_DEG
        # the route files' own validator accepts its file entry (start and goal rounded to 0.01 m)
        again = build_route(town, route.name, route_entry(route), check_waypoints=False)
        assert again.lanes == route.lanes and again.length == pytest.approx(route.length, abs=0.05)
        # the lane sequence is the shortest linked one from the first lane to the last
        assert sampler.lane_path(route.lanes[0], route.lanes[-1]) == list(route.lanes)


def test_same_seed_same_route_and_seeds_differ():
    env = gym.make("TownGym/SourceTowns-v0", observation="state", routes="random")
    seen = []
    for seed in range(6):
        obs_a, info_a = env.reset(seed=seed)
        route_a = env.unwrapped.route
        obs_b, info_b = env.reset(seed=seed)
        route_b = env.unwrapped.route
        assert info_a["route"] == info_b["route"] == RANDOM_ROUTE_NAME
        assert route_a.lanes == route_b.lanes and route_a.start == route_b.start
        assert route_a.goal == route_b.goal
        np.testing.assert_array_equal(obs_a, obs_b)
        seen.append((info_a["town"], route_a.lanes, route_a.start))
    assert len(set(seen)) == len(seen)


def test_route_option_still_picks_a_fixed_route_and_bad_settings_fail():
    env = gym.make("TownGym/Town05-v0", observation="state", routes="random")
    _, info = env.reset(seed=0, options={"route": "R3"})
    assert info["route"] == "R3" and env.unwrapped.route is get_town("CarlaTown05").routes["R3"]
    with pytest.raises(ValueError, match="routes must be one of"):
        make_config(routes="everywhere")
    with pytest.raises(ValueError, match="leave route unset"):
        make_config(routes="random", route="R0")
    assert make_config().routes == "fixed"


@pytest.mark.parametrize("town_name", TOWN_NAMES)
def test_follower_completes_sampled_routes(town_name):
    env = gym.make(f"TownGym/{town_name}-v0", observation="state", routes="random", route_commands=True,
                   start_lateral_noise=0.3, start_heading_noise=0.1, start_longitudinal_noise=2.0)
    follower = RouteFollower()
    for seed in range(3):
        env.reset(seed=100 + seed)
        follower.reset()
        while True:
            _, _, terminated, truncated, info = env.step(follower.act(env.unwrapped))
            if terminated or truncated:
                break
        ep = info["episode_metrics"]
        assert ep["termination"] == "goal" and ep["collisions"] == 0, (seed, env.unwrapped.route.lanes, ep)


# ---- task difficulty (docs/routes.md rules 3-4) on a fixed seeded set of sampled routes -------------
# The fixed routes' checks and bound (test_route_difficulty.py, examples/route_difficulty.py): no
# constant action and no uniformly random policy completes more than LIMIT_PCT % of the episodes.
# ``rd.drive(env, None, ...)`` resets with no route option, so the env samples the route from the
# reset seed: every action of one seed drives the same sampled route.

ROUTE_SEEDS_FAST = range(8)  # sampled routes per town in the default run (both checks)
ROUTE_SEEDS_SLOW = range(30)  # -m slow: every constant action and the random policy on each
MOVING_ACTIONS = [control_to_index(s, t, 0.0) for s in STEER_BINS for t in (0.5, 1.0)]
"""Half and full throttle at every steering bin: the lines and circles a constant action drives."""


@pytest.fixture(scope="module", params=TOWN_NAMES)
def random_env(request):
    return rd.state_env(request.param, routes="random")


def _constant_wins(env, seeds, actions):
    """``(seed, action)`` pairs whose constant action reaches the goal of the seed's sampled route."""
    wins, terms = [], set()
    for seed in seeds:
        for a in actions:
            o = rd.drive(env, None, a, seed)
            assert env.route.name == RANDOM_ROUTE_NAME
            terms.add(o.termination)
            if o.success:
                wins.append((seed, rd.fmt_action(a), env.route.lanes))
    return wins, terms


def test_moving_constant_actions_fail_on_sampled_routes(random_env):
    wins, terms = _constant_wins(random_env, ROUTE_SEEDS_FAST, MOVING_ACTIONS)
    assert not wins, f"{random_env.config.towns}: constant actions reach sampled goals: {wins}"
    assert terms & {"collision", "off_road", "wrong_lane"}  # the check sees real episodes


def test_random_policy_fails_on_sampled_routes(random_env):
    outs = [rd.drive(random_env, None, rd.random_policy(s), s) for s in ROUTE_SEEDS_FAST]
    assert sum(o.success for o in outs) == 0, [o.termination for o in outs]
    assert max(o.distance_m for o in outs) > 5.0  # it does drive


@pytest.mark.slow
def test_no_trivial_policy_completes_sampled_routes(random_env):
    """All 147 constant actions and the random policy on 30 sampled routes per town, at most 5 %."""
    n = len(ROUTE_SEEDS_SLOW)
    wins = np.zeros(N_ACTIONS)
    for seed in ROUTE_SEEDS_SLOW:
        wins += [o.success for o in rd.constant_action_outcomes(random_env, None, seed)]
    assert 100.0 * wins.max() / n <= LIMIT_PCT, (int(wins.argmax()), wins.max())
    outs = [rd.drive(random_env, None, rd.random_policy(s), s) for s in ROUTE_SEEDS_SLOW]
    assert rd.success_pct(outs) <= LIMIT_PCT
