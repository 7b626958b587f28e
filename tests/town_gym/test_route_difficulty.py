"""Trivial policies cannot complete the routes; the privileged follower completes every one.

Bound: no constant action (all 147) and no uniformly random policy scores more than 5 % success on
a town's protocol episode list (held-out towns: the 60-episode evaluation list; source towns their
10 episodes of the 20-episode validation list). The functions are those of
:mod:`town_gym.route_difficulty`, the figures those of ``examples/route_difficulty.py``
(docs/routes.md). Without start noise every episode of a route is the same for a constant action,
so one episode per route and action decides the whole list.
"""

import dataclasses
import math

import pytest

from cli.evaluation import held_out_episodes
from cli.protocol import validation_episodes
from town_gym import route_difficulty as rd
from town_gym.towns import TOWN_NAMES, get_town

# the real CARLA towns (OpenDRIVE): the paper's four by default, the additional three in the slow run
REAL_TOWNS = ["CarlaTown03", "CarlaTown04", "CarlaTown05", "CarlaTown06"]
EXTRA_TOWNS = [pytest.param(t, marks=pytest.mark.slow) for t in ("CarlaTown01", "CarlaTown02", "CarlaTown07")]

LIMIT_PCT = 5.0
RANDOM_SAMPLE = 20  # episodes of a list in the default run (random episodes are long); all: -m slow


VAL_EPISODES = 20  # the paper preset's validation list (val_episodes in cli/hyperparams/*.yaml)


def episode_list(town: str):
    """The protocol's episode list of ``town`` (as ``examples/route_difficulty.py`` drives it)."""
    return rd.episode_list(town, held_out_episodes, validation_episodes(VAL_EPISODES))


@pytest.fixture(scope="module", params=[*TOWN_NAMES, *REAL_TOWNS, *EXTRA_TOWNS])
def town(request):
    return request.param


@pytest.fixture(scope="module")
def env(town):
    return rd.state_env(town)


@pytest.fixture(scope="module")
def noisy_env(town):
    return rd.state_env(town, **rd.MAX_NOISE)


@pytest.fixture(scope="module")
def episodes(town):
    return episode_list(town)[1]


def test_lists_draw_every_route_of_a_held_out_town():
    for town in ("Town03", "Town04"):
        name, specs = episode_list(town)
        assert name == "evaluation" and len(specs) == 60
        assert {s.route for s in specs} == {f"R{k}" for k in range(6)}
    for town in ("Town05", "Town06"):
        name, specs = episode_list(town)
        assert name == "validation" and len(specs) == 10 and {s.town for s in specs} == {town}
    # a real town drives its namesake's list (what --set env.map=carla runs); the extra ones each route
    name, specs = episode_list("CarlaTown03")
    builtin = episode_list("Town03")[1]
    assert name == "evaluation" and {s.town for s in specs} == {"CarlaTown03"}
    assert [(s.route, s.env_seed) for s in specs] == [(s.route, s.env_seed) for s in builtin]
    name, specs = episode_list("CarlaTown07")
    assert name == "routes" and [s.route for s in specs] == [f"R{k}" for k in range(6)]


def test_no_constant_action_completes_a_route(town, env, episodes):
    per_route = {r: rd.constant_action_outcomes(env, r) for r in get_town(town).routes}
    wins = [(r, rd.fmt_action(a)) for r, outs in per_route.items() for a, o in enumerate(outs) if o.success]
    assert not wins, f"{town}: constant actions reach the goal: {wins}"
    _, best = rd.best_constant_action(per_route, [s.route for s in episodes])
    assert best <= LIMIT_PCT
    # the check sees real episodes: every action without throttle stands still, the rest move
    terms = {o.termination for outs in per_route.values() for o in outs}
    assert "stationary" in terms and terms & {"collision", "off_road", "wrong_lane"}


def test_random_policy_fails(town, env, episodes):
    outs = rd.run_list(env, episodes[:RANDOM_SAMPLE], rd.random_policy)
    assert sum(o.success for o in outs) == 0, [o.termination for o in outs]
    assert max(o.distance_m for o in outs) > 5.0  # it does drive


@pytest.mark.slow
def test_random_policy_fails_on_the_whole_list(town, env, episodes):
    assert rd.success_pct(rd.run_list(env, episodes, rd.random_policy)) <= LIMIT_PCT


def test_follower_completes_every_route(town, env):
    """Without noise an episode of the list is its route's episode: the follower completes all."""
    for r in get_town(town).routes:
        o = rd.drive(env, r, rd.follower_policy())
        assert o.success and o.collisions == 0, (town, r, o)


def test_no_line_circle_or_spiral_completes_a_route(town):
    """Model-free: whatever the car model, a constant action's path from the start pose is a
    line, a circle or a relaxing spiral; none reaches the goal even at the fastest physical speed."""
    driver = rd.GhostDriver(town)
    tried = 0
    for r, route in driver.town.routes.items():
        pose = rd.start_poses(route)
        tried += len(rd.curves_near_goal(route, pose[0], 2.0 * route.length))
        assert not rd.ghost_successes(driver, route, pose), (town, r)
    assert tried >= 6 * 4  # every route had candidate curves through its goal disc to replay


def test_model_free_check_finds_a_goal_a_line_or_circle_reaches():
    """The check can fail: with the goal moved onto the first straight (Town05 R0 runs 60 m west on
    the avenue before its turn) the line reaches it; a wide circle reaches a goal moved sideways."""
    driver = rd.GhostDriver("Town05")
    route = driver.town.routes["R0"]
    x, y, yaw = route.start
    ahead = dataclasses.replace(route, goal=(x - 55.0, y))
    assert driver.drive(ahead, rd.Curve(route.start, 0.0, math.inf)) == "goal"
    assert {c.kappa0 for c in rd.ghost_successes(driver, ahead, [route.start])} >= {0.0}
    assert driver.drive(route, rd.Curve(route.start, 0.0, math.inf)) != "goal"


@pytest.mark.slow
def test_constant_actions_fail_with_start_noise(town, noisy_env, episodes):
    sample = rd.noise_sample(episodes)
    action, best = rd.best_constant_action_noisy(noisy_env, sample)
    assert best <= LIMIT_PCT, (town, rd.fmt_action(action), best)


@pytest.mark.slow
def test_random_policy_and_follower_with_start_noise(town, noisy_env, episodes):
    assert rd.success_pct(rd.run_list(noisy_env, episodes, rd.random_policy)) <= LIMIT_PCT
    follow = rd.run_list(noisy_env, episodes, rd.follower_policy)
    pairs = zip(episodes, follow, strict=True)
    failed = [(s.route, s.env_seed, o.termination) for s, o in pairs if not o.success]
    assert not failed, (town, failed)


@pytest.mark.slow
def test_no_curve_completes_a_route_from_the_noise_box(town):
    driver = rd.GhostDriver(town)
    box = (rd.MAX_NOISE["start_lateral_noise"], rd.MAX_NOISE["start_heading_noise"])
    for r, route in driver.town.routes.items():
        assert not rd.ghost_successes(driver, route, rd.start_poses(route, *box)), (town, r)
