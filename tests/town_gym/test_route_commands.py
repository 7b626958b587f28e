"""Route commands: the junction commands match every route's geometry; the distance counts down."""

import math

import gymnasium as gym
import numpy as np
import pytest

import town_gym  # noqa: F401
from town_gym.config import make_config
from town_gym.routes.commands import (
    COMMAND_FIELDS,
    COMMAND_LOOKAHEAD,
    COMMANDS,
    FOLLOW_LANE,
    LEFT,
    RIGHT,
    STRAIGHT,
    STRAIGHT_MAX_DEG,
    RouteCommands,
    classify_turn,
    route_junctions,
)
from town_gym.towns import TOWN_NAMES, get_town
from town_gym.vehicle.follower import RouteFollower
from town_gym.views.command_observation import CommandObservation
from town_gym.views.state_observation import STATE_FIELDS, StateObservation

CASES = [(t, f"R{k}") for t in TOWN_NAMES for k in range(6)]
N_CMD = len(COMMAND_FIELDS)


def junction_runs(town, route):
    """Independent reading of the route: (first, last) lane positions of each run of junction lanes."""
    flags = [lid in town.junction_lanes for lid in route.lanes]
    runs, k = [], 0
    while k < len(flags):
        if flags[k]:
            j = k
            while j + 1 < len(flags) and flags[j + 1]:
                j += 1
            runs.append((k, j))
            k = j + 1
        else:
            k += 1
    return runs


@pytest.mark.parametrize("town_name,route_name", CASES)
def test_commands_match_heading_change_at_every_junction(town_name, route_name):
    town = get_town(town_name)
    route = town.routes[route_name]
    junctions = route_junctions(town, route)
    runs = junction_runs(town, route)
    assert [(j.first, j.last) for j in junctions] == runs
    commands = RouteCommands(town, route)
    for j in junctions:
        # the heading change of the reference path over the junction's points, from the path alone
        inside = (route.s >= j.entry) & (route.s <= j.exit)
        h = np.unwrap(route.heading[inside])
        turn = math.degrees(h[-1] - h[0])
        assert abs(turn - j.turn_deg) < 2.0, (turn, j.turn_deg)
        expected = STRAIGHT if abs(turn) < STRAIGHT_MAX_DEG else (LEFT if turn > 0 else RIGHT)
        assert j.command == expected
        # what the observation says before and inside the junction
        ahead = max(0.0, j.entry - COMMAND_LOOKAHEAD + 0.5)
        assert commands.at(ahead) == (expected, pytest.approx(j.entry - ahead))
        assert commands.at(0.5 * (j.entry + j.exit)) == (expected, 0.0)
    # the route tags name the turns the commands give
    given = {COMMANDS[j.command] for j in junctions}
    if "left_turn" in route.tags or "u_turn" in route.tags:
        assert "left" in given
    if "right_turn" in route.tags:
        assert "right" in given
    if not junctions:  # ramps and ring-highway curves are lane following, as in CARLA
        assert commands.at(0.0) == (FOLLOW_LANE, pytest.approx(route.length))


def test_classify_turn_thresholds():
    assert classify_turn(0.0) == STRAIGHT
    assert classify_turn(STRAIGHT_MAX_DEG - 0.1) == STRAIGHT
    assert classify_turn(-(STRAIGHT_MAX_DEG - 0.1)) == STRAIGHT
    assert classify_turn(STRAIGHT_MAX_DEG) == LEFT
    assert classify_turn(-90.0) == RIGHT
    assert classify_turn(180.0) == LEFT  # a U-turn (the Michigan left) is a left


def test_follow_lane_far_from_a_junction_and_after_the_last():
    town = get_town("Town05")
    route = town.routes["R0"]
    (j,) = route_junctions(town, route)
    commands = RouteCommands(town, route)
    assert j.entry > COMMAND_LOOKAHEAD + 5.0
    assert commands.at(0.0) == (FOLLOW_LANE, pytest.approx(j.entry))
    assert commands.at(j.exit + 1.0) == (FOLLOW_LANE, pytest.approx(route.length - j.exit - 1.0))


@pytest.mark.parametrize("town_name,route_name", [("Town03", "R2"), ("Town03", "R5"), ("Town06", "R3"),
                                                  ("Town04", "R0")])
def test_distance_decreases_as_the_follower_drives(town_name, route_name):
    env = gym.make(f"TownGym/{town_name}-v0", observation="state", route_commands=True)
    plain = gym.make(f"TownGym/{town_name}-v0", observation="state")
    assert env.observation_space.shape == (len(STATE_FIELDS) + N_CMD,)
    obs, _ = env.reset(seed=0, options={"route": route_name})
    base, _ = plain.reset(seed=0, options={"route": route_name})
    core = env.unwrapped
    junctions = route_junctions(core.town, core.route)
    follower = RouteFollower()
    prev_d, prev_rho, seen = obs[-1], core.path_state.progress, set()
    while True:
        action = follower.act(core)
        obs, _, terminated, truncated, info = env.step(action)
        base, *_ = plain.step(action)
        np.testing.assert_array_equal(obs[:-N_CMD], base)  # the state part is untouched
        onehot, d = obs[-N_CMD:-1], float(obs[-1])
        assert onehot.sum() == 1.0
        command = int(np.argmax(onehot))
        seen.add(command)
        rho = core.path_state.progress
        crossed_exit = any(prev_rho < j.exit <= rho for j in junctions)
        if not crossed_exit:
            assert d <= prev_d + 1e-4, (rho, d, prev_d)
        for j in junctions:
            if j.entry <= rho < j.exit:
                assert (command, d) == (j.command, 0.0)
        prev_d, prev_rho = d, rho
        if terminated or truncated:
            break
    assert info["termination"] == "goal"
    assert seen == {FOLLOW_LANE} | {j.command for j in junctions}


class _ImageObservation:
    """A stand-in image observation (the camera needs its raster; the wrapper only sees the space)."""

    def space(self):
        return gym.spaces.Box(0, 255, (4, 4, 3), dtype=np.uint8)

    def reset(self, view, rng):
        pass

    def observe(self, view):
        return np.full((4, 4, 3), 7, dtype=np.uint8)


def test_command_wraps_dict_and_image_observations():
    from town_gym.views.step_view import view_at_rest

    town = get_town("Town05")
    route = town.routes["R2"]
    view = view_at_rest(town, route, *route.start)
    image = CommandObservation(_ImageObservation(), "camera")
    assert set(image.space().spaces) == {"camera", "command"}
    image.reset(view, np.random.default_rng(0))
    obs = image.observe(view)
    assert obs["camera"].shape == (4, 4, 3) and image.space().contains(obs)
    np.testing.assert_array_equal(obs["command"], RouteCommands(town, route).vector(0.0))

    class _Dict(_ImageObservation):
        def space(self):
            return gym.spaces.Dict({"camera": super().space()})

        def observe(self, view):
            return {"camera": super().observe(view)}

    both = CommandObservation(_Dict(), "dict")
    assert set(both.space().spaces) == {"camera", "command"}
    both.reset(view, np.random.default_rng(0))
    assert both.space().contains(both.observe(view))
    state = CommandObservation(StateObservation(make_config(observation="state")), "state")
    state.reset(view, np.random.default_rng(0))
    assert state.space().contains(state.observe(view))


def test_default_observations_are_not_wrapped():
    """Off by default: the paper's observation types come out unchanged."""
    assert make_config().route_commands is False
    env = gym.make("TownGym/Town05-v0", observation="state")
    assert type(env.unwrapped._observation) is StateObservation
    assert env.observation_space.shape == (len(STATE_FIELDS),)
    with pytest.raises(ValueError, match="route_commands must be true or false"):
        make_config(route_commands="yes")
