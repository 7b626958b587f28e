"""The privileged route follower completes every route of every built town and tracks tight paths."""

import math

import gymnasium as gym
import numpy as np
import pytest

import town_gym  # noqa: F401
from town_gym.road.town import Route
from town_gym.routes.reference_path import ReferencePath
from town_gym.towns import TOWN_NAMES
from town_gym.vehicle.actions import index_to_control
from town_gym.vehicle.dynamics import EgoParams, initial_state, step
from town_gym.vehicle.follower import FollowerConfig, RouteFollower

CASES = [(t, f"R{k}") for t in TOWN_NAMES for k in range(6)]


@pytest.fixture(scope="module")
def envs():
    return {t: gym.make(f"TownGym/{t}-v0", observation="state") for t in TOWN_NAMES}


@pytest.mark.parametrize("town,route", CASES)
def test_follower_completes_route(envs, town, route):
    env = envs[town]
    env.reset(seed=0, options={"route": route})
    follower = RouteFollower()
    off_road = wrong_lane = 0
    while True:
        obs, reward, terminated, truncated, info = env.step(follower.act(env.unwrapped))
        off_road += info["off_road"]
        wrong_lane += info["wrong_lane"]
        if terminated or truncated:
            break
    ep = info["episode_metrics"]
    assert ep["termination"] == "goal", ep
    assert ep["success"] and ep["collisions"] == 0
    assert off_road == 0 and wrong_lane == 0
    assert ep["distance_m"] > 0.9 * env.unwrapped.route.length
    assert ep["mean_off_center_m"] < 0.3


# ---- synthetic paths: geometry the follower has not been tuned on ----------------------------

def synthetic_route(pieces, spacing=0.25):
    """A route from ``(length m, curvature 1/m)`` pieces, starting at the origin heading east."""
    x = y = h = 0.0
    points, headings = [(x, y)], [h]
    for length, kappa in pieces:
        n = max(1, math.ceil(length / spacing))
        for _ in range(n):
            d = length / n
            if kappa == 0.0:
                x, y = x + d * math.cos(h), y + d * math.sin(h)
            else:
                h1 = h + kappa * d
                x, y = x + (math.sin(h1) - math.sin(h)) / kappa, y - (math.cos(h1) - math.cos(h)) / kappa
                h = h1
            points.append((x, y))
            headings.append(h)
    path = np.array(points)
    s = np.r_[0.0, np.cumsum(np.hypot(*np.diff(path, axis=0).T))]
    return Route("S", "synthetic", (), (0.0, 0.0, 0.0), tuple(path[-1]), path, s, np.array(headings), ())


class PathDriver:
    """The env's interface to the follower (ego, reference, params, path_state), without a town."""

    def __init__(self, route, lateral=0.0, heading=0.0, dt=0.05):
        self.params = EgoParams()
        self.reference = ReferencePath(route)
        self.dt = dt
        self.ego = initial_state(self.params, -lateral * math.sin(heading), lateral, heading)
        self.path_state = self.reference.project(self.ego, None, dt)

    def drive(self, follower, max_time=120.0):
        """Run to 2 m before the end; return (max |lateral| after the first 20 m, max v^2 kappa, time)."""
        follower.reset()
        worst_lat = worst_ay = t = 0.0
        while self.path_state.progress < self.reference.length - 2.0 and t < max_time:
            steer, throttle, brake = index_to_control(follower.act(self))
            self.ego = step(self.params, self.ego, steer, throttle, brake, self.dt)
            self.path_state = self.reference.project(self.ego, self.path_state.index, self.dt)
            t += self.dt
            if self.path_state.progress > 20.0:
                worst_lat = max(worst_lat, abs(self.path_state.lateral))
            kappa = abs(self.reference.curvature_at(self.path_state.progress))
            worst_ay = max(worst_ay, self.ego.speed**2 * kappa)
        return worst_lat, worst_ay, t


PI = math.pi
SHAPES = {
    "left_90_r6": [(20, 0), (PI / 2 * 6, 1 / 6), (20, 0)],
    "right_90_r8": [(20, 0), (PI / 2 * 8, -1 / 8), (20, 0)],
    "hairpin_r5": [(20, 0), (PI * 5, 1 / 5), (20, 0)],
    "s_bend_r7": [(20, 0), (7 * PI / 3, 1 / 7), (7 * PI / 3, -1 / 7), (20, 0)],
    # right-hand traffic: a right turn in, three quarters anticlockwise round the island, a right turn out
    "roundabout_r12": [(20, 0), (1.5 * PI, -1 / 6), (18 * PI, 1 / 12), (1.5 * PI, -1 / 6), (20, 0)],
    "highway_curve_r40": [(40, 0), (40 * PI / 2, 1 / 40), (40, 0)],
}


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_follower_tracks_tight_paths(shape):
    route = synthetic_route(SHAPES[shape])
    worst_lat, worst_ay, t = PathDriver(route).drive(RouteFollower())
    assert worst_lat < 0.25, worst_lat
    assert worst_ay < 1.5 * FollowerConfig().max_lateral_accel  # the speed plan slows for the curves
    assert t < 1.6 * route.length / FollowerConfig().cruise_speed + 5.0  # and does not crawl


@pytest.mark.parametrize("lateral,heading", [(0.7, 0.3), (-0.7, -0.3), (0.5, -0.3)])
def test_follower_recovers_from_a_start_offset(lateral, heading):
    route = synthetic_route(SHAPES["roundabout_r12"])
    worst_lat, _, _ = PathDriver(route, lateral, heading).drive(RouteFollower())
    assert worst_lat < 0.25, worst_lat


def test_speed_plan_brakes_in_time_for_a_curve():
    follower = RouteFollower()
    cfg = follower.config
    route = synthetic_route([(30, 0), (PI / 2 * 6, 1 / 6), (20, 0)])
    ref = ReferencePath(route)
    v_curve = math.sqrt(cfg.max_lateral_accel * 6)
    assert follower.target_speed(ref, 0.0) == pytest.approx(cfg.cruise_speed)
    # approaching the curve, never above what braking allows (the path's curvature, taken at its
    # vertices, reaches the arc's within one 0.5 m preview sample of the arc's start)
    for s in np.arange(20.0, 30.0, 0.5):
        assert follower.target_speed(ref, s) ** 2 <= v_curve**2 + 2 * cfg.plan_decel * (30.5 - s) + 1e-9
    assert follower.target_speed(ref, 29.0) < cfg.cruise_speed
    assert follower.target_speed(ref, 35.0) == pytest.approx(v_curve, rel=0.02)


def test_drive_all_routes_example_writes_summary(tmp_path, capsys, load_example):
    import json

    module = load_example("drive_all_routes")
    assert module.main(["--out", str(tmp_path), "--towns", "Town05"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["n_routes"] == 6 and summary["n_success"] == 6
    assert [r["route"] for r in summary["routes"]] == [f"R{k}" for k in range(6)]
    assert {"success", "termination", "distance_m", "steps", "mean_speed_kmh"} <= set(summary["routes"][0])
    table = (tmp_path / "summary.md").read_text()
    assert "| Town05 | R3 | yes | goal |" in table
    assert "| Town05 | R0 |" in capsys.readouterr().out
