"""How far trivial policies get on a route: the checks behind the route-difficulty figures.

A route that a policy holding one action, or picking actions uniformly at random, can complete
measures nothing. This module drives such policies on a town's routes through the env and holds
the model-free check:

- :func:`drive` runs one episode with a constant action or a policy and returns its
  :class:`Outcome`; :func:`constant_action_outcomes` holds each of the 147 actions;
  :func:`random_policy` and :func:`follower_policy` (the privileged route follower) make policies;
  :func:`run_list`, :func:`best_constant_action`, :func:`summarise` pool the outcomes of an
  episode list (any items with ``route`` and ``env_seed``, such as the CLI's ``Episode``).
- The model-free check (:func:`ghost_successes`): lines, circles and relaxing spirals from the
  start pose (:func:`start_poses`, with start noise from the corners of the noise box), replayed by
  :class:`GhostDriver` as fast as physics allows through the env's own termination checks.

Everything runs on the privileged ``state`` observation (the fastest; the observation does not
change what the car does). ``examples/route_difficulty.py`` prints the figures of docs/routes.md on
the protocol's episode lists; ``tests/town_gym/test_route_difficulty.py`` asserts their bounds.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from town_gym.towns import HELD_OUT_TOWNS, TOWN_NAMES, get_town
from town_gym.vehicle.actions import N_ACTIONS, index_to_control

MAX_NOISE = {"start_lateral_noise": 0.7, "start_heading_noise": 0.3}  # m, rad: EnvConfig's upper bounds
NOISE_SAMPLE = 2  # noisy episodes per route of a list driven by every constant action


@dataclass(frozen=True)
class RouteEpisode:
    """One episode of a list: the town, the route and the reset seed."""

    town: str
    route: str
    env_seed: int


def episode_list(
    town: str, held_out: Callable[[str], Sequence], validation: Sequence
) -> tuple[str, list[RouteEpisode]]:
    """A town's episode list from the protocol's lists: ``("evaluation", ...)`` or ``("validation", ...)``.

    A real town (``CarlaTown03``) has its built-in namesake's list (what ``--set env.map=carla``
    drives), with the town renamed; one without a namesake (Town01, Town02, Town07) has
    ``("routes", 6)``: each route once, seed 0.

    Args:
        town: the town name.
        held_out: the protocol's evaluation list of a held-out town (``cli.evaluation.held_out_episodes``).
        validation: the protocol's validation list, all source towns (``cli.protocol.validation_episodes``).
    """
    base = town.removeprefix("Carla")
    if base not in TOWN_NAMES:
        return "routes", [RouteEpisode(town, r, 0) for r in sorted(get_town(town).routes)]
    if base in HELD_OUT_TOWNS:
        name, specs = "evaluation", held_out(base)
    else:
        name, specs = "validation", [s for s in validation if s.town == base]
    return name, [RouteEpisode(town, s.route, s.env_seed) for s in specs]


# --------------------------------------------------------------------------------------------
# Episodes
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Outcome:
    """How one episode ended.

    Attributes:
        success: the goal was reached.
        termination: the env's termination mode, ``"timeout"``, or ``"stationary"`` when a
            constant action left the car standing still (see :func:`drive`).
        steps: control steps driven.
        distance_m: distance driven, m.
        collisions: collision events.
        lane_invasions: lane-invasion events.
        off_center_m: mean distance to the reference path, m.
        mean_speed_kmh: mean speed, km/h.
    """

    success: bool
    termination: str
    steps: int
    distance_m: float
    collisions: int = 0
    lane_invasions: int = 0
    off_center_m: float = 0.0
    mean_speed_kmh: float = 0.0


def noise_sample(specs: Sequence[RouteEpisode], per_route: int = NOISE_SAMPLE) -> list[RouteEpisode]:
    """The first ``per_route`` episodes of each route in a list (in list order)."""
    seen: dict[str, int] = {}
    out = []
    for s in specs:
        if seen.get(s.route, 0) < per_route:
            seen[s.route] = seen.get(s.route, 0) + 1
            out.append(s)
    return out


def state_env(town: str, **env_kwargs):
    """An unwrapped :class:`town_gym.env.TownDrivingEnv` on one town with the state observation.

    ``Town03`` here is the built-in town (``map="builtin"``), ``CarlaTown03`` the real one.
    """
    from town_gym.env import TownDrivingEnv

    return TownDrivingEnv(towns=(town,), observation="state", **{"map": "builtin", **env_kwargs})


def drive(env, route: str, policy, seed: int | None = 0) -> Outcome:
    """Drive one episode of ``route`` with a constant action (an int) or a policy ``f(env) -> action``.

    A constant-action episode stops early, as a failure, once the car's state repeats exactly
    from one step to the next: the car stands still under the held action, and nothing but the
    low-speed timer can change any more (the 77 actions without throttle never move the car).

    Args:
        env: an unwrapped env on the route's town (see :func:`state_env`).
        route: the route name.
        policy: an action index held for the whole episode, or a function called every step.
        seed: the reset seed (it draws the start-pose noise when the env has any).
    """
    env.reset(seed=seed, options={"route": route})
    constant = isinstance(policy, (int, np.integer))
    prev = env.ego
    while True:
        _, _, terminated, truncated, info = env.step(int(policy) if constant else policy(env))
        if terminated or truncated:
            ep = info["episode_metrics"]
            return Outcome(
                bool(ep["success"]), str(ep["termination"]), int(ep["steps"]), float(ep["distance_m"]),
                int(ep["collisions"]), int(ep["lane_invasions"]), float(ep["mean_off_center_m"]),
                float(ep["mean_speed_kmh"]),
            )
        if constant and env.ego == prev:
            m = env.metrics
            return Outcome(False, "stationary", m.steps, m.distance, m.collisions, m.invasions)
        prev = env.ego


def constant_action_outcomes(env, route: str, seed: int | None = 0) -> list[Outcome]:
    """The outcome of holding each of the 147 actions for one episode of ``route`` (index order)."""
    return [drive(env, route, a, seed) for a in range(N_ACTIONS)]


def random_policy(seed: int) -> Callable:
    """A policy drawing each step's action uniformly from the 147, from a generator seeded with ``seed``."""
    rng = np.random.default_rng(seed)
    return lambda env: int(rng.integers(N_ACTIONS))


def follower_policy(seed: int | None = None) -> Callable:
    """The privileged :class:`~town_gym.vehicle.follower.RouteFollower` for one episode (``seed`` unused)."""
    from town_gym.vehicle.follower import RouteFollower

    follower = RouteFollower()
    return lambda env: follower.act(env)


def run_list(env, specs: Sequence[RouteEpisode], make_policy: Callable) -> list[Outcome]:
    """Drive every episode of a list; ``make_policy(env_seed)`` gives each episode's policy."""
    return [drive(env, s.route, make_policy(s.env_seed), s.env_seed) for s in specs]


def success_pct(outcomes: Sequence[Outcome]) -> float:
    """Percentage of successful episodes."""
    return 100.0 * sum(o.success for o in outcomes) / len(outcomes) if outcomes else 0.0


def best_constant_action(
    per_route: dict[str, Sequence[Outcome]], routes_of_list: Sequence[str]
) -> tuple[int, float]:
    """The constant action with the highest success on an episode list, and that success in %.

    Args:
        per_route: route -> the 147 outcomes of :func:`constant_action_outcomes`.
        routes_of_list: the route of each episode (without start noise an episode's outcome is its
            route's).
    """
    wins = np.zeros(N_ACTIONS)
    for r in routes_of_list:
        wins += [o.success for o in per_route[r]]
    best = int(np.argmax(wins))
    return best, 100.0 * float(wins[best]) / max(len(routes_of_list), 1)


def best_constant_action_noisy(env, specs: Sequence[RouteEpisode]) -> tuple[int, float]:
    """Like :func:`best_constant_action`, every action driven on every (noisy) episode of ``specs``."""
    wins = [success_pct(run_list(env, specs, lambda seed, a=a: a)) for a in range(N_ACTIONS)]
    best = int(np.argmax(wins))
    return best, wins[best]


def summarise(outcomes: Sequence[Outcome]) -> dict[str, float]:
    """Pooled metrics of episodes.

    Success %, collisions/km and invasions/100 m (totals over the total distance), mean off-centre
    m and speed km/h (means of the episodes' means), distance km.
    """
    dist = sum(o.distance_m for o in outcomes)
    return {
        "success_pct": success_pct(outcomes),
        "collisions_per_km": 1000.0 * sum(o.collisions for o in outcomes) / dist if dist else 0.0,
        "invasions_per_100m": 100.0 * sum(o.lane_invasions for o in outcomes) / dist if dist else 0.0,
        "off_center_m": float(np.mean([o.off_center_m for o in outcomes])),
        "mean_speed_kmh": float(np.mean([o.mean_speed_kmh for o in outcomes])),
        "distance_km": dist / 1000.0,
    }


# --------------------------------------------------------------------------------------------
# Model-free check: lines, circles and relaxing spirals, driven as fast as physics allows
# --------------------------------------------------------------------------------------------

MAX_ACCEL = 6.0  # m/s^2: bound on any car's forward acceleration (0-100 km/h in 4.6 s)
LATERAL_LIMIT = 1.05 * 1.0 * 9.81  # m/s^2: 1.05 mu g on dry asphalt (mu 1.0), the dynamics' grip bound
TOP_SPEED = 62.5  # m/s: 225 km/h, the Model 3's electronically limited top speed
SPIRAL_LENGTHS = (math.inf, 160.0, 80.0, 40.0, 20.0, 10.0)  # m: s0 of kappa0 / (1 + s / s0); inf: circle
CURVATURES = np.concatenate([-np.geomspace(0.3, 1e-4, 420), [0.0], np.geomspace(1e-4, 0.3, 420)])
"""Initial curvatures tried, 1/m, 2 % apart: the circles through a 2 m goal disc 20 m or more off
the start line span at least 10 %."""
GOAL_SLACK = 0.5  # m beyond the goal radius for the geometric pre-filter (the replay decides)


@dataclass(frozen=True)
class Curve:
    """A constant-action path shape: curvature ``kappa0 / (1 + s / s0)`` from a start pose.

    Attributes:
        start: (x, y, heading) start pose, m and rad.
        kappa0: initial curvature, 1/m (positive left; 0 with ``s0 = inf``: a line).
        s0: relaxation length, m (``inf``: a circle).
    """

    start: tuple[float, float, float]
    kappa0: float
    s0: float

    def kappa(self, s: float) -> float:
        """Curvature after arc length ``s``, 1/m."""
        return self.kappa0 if math.isinf(self.s0) else self.kappa0 / (1.0 + s / self.s0)

    def turn(self, s):
        """Heading change after arc length ``s`` (float or array), rad."""
        if math.isinf(self.s0):
            return self.kappa0 * s
        return self.kappa0 * self.s0 * np.log1p(s / self.s0)


def curves_near_goal(route, start: tuple[float, float, float], reach: float) -> list[Curve]:
    """The curves of the family that pass within ``GOAL_RADIUS + GOAL_SLACK`` of the goal.

    For each relaxation length the initial curvatures whose curve passes near the goal within
    ``reach`` metres form runs of neighbouring values; each run contributes its two ends, its
    middle and its closest curve.
    """
    from town_gym.task.termination import GOAL_RADIUS

    ds = 1.0
    s = np.arange(ds, reach + ds, ds)
    out = []
    for s0 in SPIRAL_LENGTHS:
        th = start[2] + Curve(start, CURVATURES[:, None], s0).turn(s[None, :] - 0.5 * ds)
        x = start[0] + np.cumsum(np.cos(th), axis=1) * ds
        y = start[1] + np.cumsum(np.sin(th), axis=1) * ds
        miss = np.hypot(x - route.goal[0], y - route.goal[1]).min(axis=1)
        idx = np.flatnonzero(miss < GOAL_RADIUS + GOAL_SLACK)
        if len(idx) == 0:
            continue
        for run in np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1):
            pick = {run[0], run[-1], run[len(run) // 2], run[np.argmin(miss[run])]}
            out += [Curve(start, float(CURVATURES[k]), s0) for k in sorted(pick)]
    return out


class GhostDriver:
    """Replays a :class:`Curve` at the fastest speed physics allows, through the env's own checks.

    The speed profile is the pointwise largest any car can have on the curve from rest: forward
    acceleration at most :data:`MAX_ACCEL`, lateral acceleration at most :data:`LATERAL_LIMIT`,
    speed at most :data:`TOP_SPEED`. Every termination but the timeout depends on the path
    (collision, goal, overshoot) or on the time spent on it (the off-road, wrong-lane and low-speed
    timers), so a slower car on the same path ends no later: if this replay misses the goal, no
    car driving that path reaches it. The car is the env's ego box, its body along the path; the
    checks are the env's (:class:`~town_gym.road.lane_monitor.LaneMonitor`, ``StructureIndex``,
    ``TerminationTracker``, :class:`~town_gym.routes.reference_path.ReferencePath`). A circle stops
    after one lap (it only repeats itself).

    Args:
        town: the town name, or a built :class:`~town_gym.road.town.Town` (a town whose routes are
            being designed).
        dt: control step, s.
        max_steps: the env's horizon, steps.
    """

    SUBSTEPS = 4  # pose integration steps per control step

    def __init__(self, town, dt: float = 0.05, max_steps: int = 2000) -> None:
        from town_gym.road.collision import StructureIndex
        from town_gym.road.lane_monitor import LaneMonitor
        from town_gym.task.termination import TerminationTracker
        from town_gym.vehicle.dynamics import EgoParams

        self.town = get_town(town) if isinstance(town, str) else town
        self.dt = dt
        self.params = EgoParams()
        self.lanes = LaneMonitor(self.town)
        self.structures = StructureIndex(self.town.structures)
        self.tracker = TerminationTracker(dt, max_steps)
        self._refs: dict = {}

    def drive(self, route, curve: Curve) -> str:
        """The termination mode of the replay on a :class:`~town_gym.road.town.Route` of the town.

        ``"goal"`` when the curve completes it, ``"lap"`` when a circle closed without reaching it.
        """
        from town_gym.angles import wrap_angle
        from town_gym.env import KMH
        from town_gym.routes.reference_path import ReferencePath
        from town_gym.task.termination import GOAL_RADIUS, OVERSHOOT_MARGIN
        from town_gym.vehicle.dynamics import EgoState

        key = (route.name, route.goal)
        ref = self._refs.get(key)
        if ref is None:
            ref = self._refs[key] = ReferencePath(route)
        length, width = self.params.length, self.params.width
        x, y, yaw0 = curve.start
        s = v = 0.0
        lap = 2.0 * math.pi / abs(curve.kappa0) if math.isinf(curve.s0) and curve.kappa0 else math.inf
        ego = EgoState(x, y, wrap_angle(yaw0), 0.0, length, width)
        self.lanes.reset(ego, route.lanes[0])
        touching = set(self.structures.overlapping(x, y, ego.yaw, length, width, ego.corners()))
        self.tracker.reset()
        ps = ref.project(ego, None, self.dt)
        h = self.dt / self.SUBSTEPS
        while s < lap:
            for _ in range(self.SUBSTEPS):
                k = abs(curve.kappa(s))
                grip = math.sqrt(LATERAL_LIMIT / k) if k > 0.0 else TOP_SPEED
                v1 = min(v + MAX_ACCEL * h, grip, TOP_SPEED)
                ds = 0.5 * (v + v1) * h
                th = yaw0 + float(curve.turn(s + 0.5 * ds))
                x, y, s, v = x + ds * math.cos(th), y + ds * math.sin(th), s + ds, v1
            yaw = wrap_angle(yaw0 + float(curve.turn(s)))
            ego = EgoState(x, y, yaw, v, length, width)
            self.lanes.update(ego)
            now = set(self.structures.overlapping(x, y, yaw, length, width, ego.corners()))
            n_col, touching = len(now - touching), now
            ps = ref.project(ego, ps.index, self.dt)
            mode, _ = self.tracker.update(
                off_road=self.lanes.state.off_road, wrong_lane=self.lanes.state.wrong_lane,
                speed_kmh=v * KMH, n_collisions=n_col,
                goal=math.hypot(x - ref.goal[0], y - ref.goal[1]) < GOAL_RADIUS,
                overshoot=ps.progress > ref.goal_progress + OVERSHOOT_MARGIN,
            )
            if mode is not None:
                return mode
        return "lap"


def start_poses(route, lateral: float = 0.0, heading: float = 0.0) -> list[tuple[float, float, float]]:
    """The route's start pose, and with noise the corners and edge middles of the noise box.

    Args:
        route: the route.
        lateral: half-width of the lateral start offset, m (positive to the left).
        heading: half-width of the heading offset, rad.
    """
    x, y, yaw = route.start
    return [
        (x - d * math.sin(yaw), y + d * math.cos(yaw), yaw + e)
        for d in sorted({-lateral, 0.0, lateral})
        for e in sorted({-heading, 0.0, heading})
    ]


def ghost_successes(driver: GhostDriver, route, poses: Sequence[tuple[float, float, float]]) -> list[Curve]:
    """The curves of the family from the given start poses whose fastest replay reaches the goal.

    Curves are followed for twice the route's length (a curve that needs longer loops away from
    the road network).
    """
    wins = []
    for pose in poses:
        for curve in curves_near_goal(route, pose, 2.0 * route.length):
            if driver.drive(route, curve) == "goal":
                wins.append(curve)
    return wins


# --------------------------------------------------------------------------------------------
# The tables
# --------------------------------------------------------------------------------------------


def fmt_action(a: int) -> str:
    """An action index with its controls."""
    s, t, b = index_to_control(a)
    lon = f"throttle {t:.1f}" if t > 0 else (f"brake {b:.1f}" if b > 0 else "coast")
    return f"{a} (steer {s:+.2f}, {lon})"
