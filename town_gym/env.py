"""The town driving environment (Gymnasium API)."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from town_gym.angles import wrap_angle
from town_gym.config import EnvConfig, domain_label, make_config, map_town
from town_gym.road.collision import StructureIndex, boxes_overlap
from town_gym.road.lane_monitor import LaneMonitor
from town_gym.routes import MIN_START_S
from town_gym.routes.reference_path import PathState, ReferencePath
from town_gym.task.metrics import EpisodeMetrics
from town_gym.task.reward import RewardInputs, reward_terms, total
from town_gym.task.termination import GOAL_RADIUS, OVERSHOOT_MARGIN, TerminationTracker
from town_gym.vehicle.actions import (
    _CONTROLS,
    CONTINUOUS_SPACE_SHAPE,
    N_ACTIONS,
    continuous_to_control,
    validate_action,
)
from town_gym.vehicle.dynamics import EgoState, initial_state
from town_gym.vehicle.dynamics import step as dynamics_step
from town_gym.views.observations import make_observation
from town_gym.views.step_view import StepView

KMH = 3.6  # (km/h) / (m/s)
HEADING_NORMALISATION = "e_head = |wrap(yaw - path_heading)| / pi, in [0, 1]"
RESET_OPTIONS = ("town", "route")


def _get_town(name: str):
    from town_gym.towns import get_town

    return get_town(name)


class TownDrivingEnv(gym.Env):
    """Drive a Tesla-Model-3-sized car along a fixed route in a CARLA-like town.

    ## Description

    A reproduction of the paper's CARLA protocol without a simulator server: four towns echoing
    CARLA's Town03-Town06 (highway-env lanes as geometry, static scenery as polygons), six fixed
    routes R0-R5 each. Each episode picks a town of the env's pool uniformly, then a route of it
    uniformly (or the ones given in ``reset(options=...)``), places the car at the route's start
    at rest, and asks the agent to reach the goal. The reference path of the route drives the
    reward, the terminations and success; the paper's agents never observe it (the camera
    observation), the privileged ``state`` observation does.

    This class subclasses ``gymnasium.Env`` directly, not highway-env's ``AbstractEnv``:
    ``AbstractEnv`` brings a shallowly-merged config dict (typos become defaults), a ``Vehicle``
    whose bicycle uses the car length as wheelbase and reverses under braking, a closest-lane scan
    over every lane each step, and per-frame redrawing of every lane. From highway-env we reuse the
    ``RoadNetwork`` and lane classes as geometry (through ``town_gym.road.town``).

    ## Action Space

    ``Discrete(147)`` (the default, ``action="discrete"``): index = ``i_steer * 21 + i_long`` over steer
    ``[-0.5, -0.25, -0.1, 0.0, 0.1, 0.25, 0.5]`` and longitudinal command
    ``[-1.0, -0.9, ..., 1.0]`` (positive throttle, negative brake magnitude); see
    :mod:`town_gym.vehicle.actions` (``ACTION_TABLE``, ``index_to_control``, ``control_to_index``). Steer 1
    is a 70 deg front-wheel angle at standstill (CARLA's Model 3), narrowing with speed along
    CARLA's steering curve (70 % at 120 km/h) and reached at a limited rate, so the table's steer
    0.5 is 35 deg at standstill; the car is a friction-limited dynamic single-track model
    (:mod:`town_gym.vehicle.dynamics`, ``docs/dynamics.md``). An index outside
    ``[0, 147)``, a float or an array of another shape raises ``ValueError``.

    ``action="continuous"``: ``Box(-1, 1, (2,), float32)``, ``[steer, longitudinal]``: steer over
    the full ``[-1, 1]``, longitudinal positive throttle, negative brake magnitude, into the same
    dynamics (a table action's bins as a vector drive exactly as its index). Values outside
    ``[-1, 1]`` are clipped; another shape or a non-finite value raises ``ValueError``.

    ## Observation Space

    Pluggable (``observation=`` argument, :mod:`town_gym.views.observations`): ``"camera"``, the
    default (the paper's front RGB camera, ``Box(0, 255, (128, 128, 3), uint8)``, channel-last),
    ``"birdview"`` (top-down), ``"dict"`` (camera and state) from :mod:`town_gym.views.camera.observation`,
    and ``"state"``, a privileged ``Box(28,)`` float32 vector (it sees the reference path, which
    the paper's agents never do; use it for baselines and upper bounds only). By default
    (``state_units="scaled"``) each entry is its raw value over the scale below, so that values
    while driving lie in about ``[-1, 1]`` (on the routes every entry but the curvatures within 3,
    curvatures up to 5 in CARLA's tight junction corners; the box bounds are the raw bounds over
    the same scales); ``state_units="raw"`` gives the raw units:

    | index | field | raw unit | scale |
    |-------|-------|----------|-------|
    | 0 | speed | m/s | 10 |
    | 1 | lateral offset from the reference path (+ left) | m | 2 |
    | 2, 3 | sin, cos of the heading error | - | 1 |
    | 4, 5 | velocity along / across the path | m/s | 10 |
    | 6-9 | path curvature 0, 5, 10, 20 m ahead | 1/m | 0.1 |
    | 10-17 | path points 5, 10, 20, 40 m ahead, ego frame (x fwd, y left) | m | 5, 10, 20, 40 |
    | 18, 19 | distance to the current lane's left / right edge | m | 3.5 |
    | 20, 21 | off-road, wrong-lane indicators | - | 1 |
    | 22 | remaining arc length to the goal | m | 100 |
    | 23 | straight-line distance to the goal | m | 100 |
    | 24-26 | last steer, throttle, brake | - | 1 |
    | 27 | low-speed counter as a fraction of 10 s | - | 1 |

    (``town_gym.views.state_observation.STATE_SCALES``.) With traffic or pedestrians on, 6 slots of 8
    follow (``Box(76,)``): the nearest road users (``town_gym.views.state_observation.NEIGHBOUR_FIELDS``,
    positions over 50 m and velocities over 10 m/s when scaled, ``docs/traffic.md``).

    ## Rewards

    The paper's equation (:mod:`town_gym.task.reward`): ``50 Δρ - 10 min(d_lat, 1.5)^2 - 20 wl
    - 50 min(e_head, 0.5)^2 - (|v_par - 5| + 2 |v_perp| + 2 [v_par < -0.5]) + r_slow - 20 off
    - 5 n_inv - 500 n_col + 200 goal - 0.05``, with ``e_head = |Δψ| / π``. Every term is in
    ``info["reward_terms"]`` (they sum to the reward) and every raw quantity in ``info``.
    ``reward_scale`` (default 1: the paper's units) multiplies the reward and its terms;
    ``info["episode_metrics"]["return"]`` stays in the paper's units.

    ## Starting State

    The route's start pose (x, y, heading), at rest, no steering. By default there is no noise:
    the episode is fully determined by the (town, route) pair and the actions, as with the paper's
    fixed start poses. ``start_lateral_noise`` (m), ``start_heading_noise`` (rad) and
    ``start_longitudinal_noise`` (m, along the route's first lane, never off it) add uniform
    offsets drawn from the seeded ``np_random``, so that a deterministic policy meets more than
    one episode per route (``town-gym``'s protocol turns them on).

    ## Episode End

    Terminated (``info["termination"]``, :mod:`town_gym.task.termination`): ``"goal"`` (within 2.0 m),
    ``"collision"`` (with a solid structure, or another road user when traffic or pedestrians are
    on), ``"off_road"`` (1.0 s continuous), ``"wrong_lane"`` (3.0 s continuous), ``"low_speed"``
    (below 1.0 km/h for 10 s), ``"overshoot"`` (2 m past the goal along the path without reaching
    it). Off-road and wrong-lane only count after a 1.0 s
    grace period. Truncated: ``"timeout"`` after ``max_steps`` (2000) steps. At the end
    ``info["episode_metrics"]`` holds the per-episode metrics of :mod:`town_gym.task.metrics`, also when
    Gymnasium's ``TimeLimit`` (``gym.make(id, max_episode_steps=N)``) truncates first: the
    registered ids wrap it in :class:`EpisodeEndMetrics`, which adds them with
    ``termination="timeout"``. The env
    never writes ``info["episode"]``: that key belongs to Gymnasium's ``RecordEpisodeStatistics``
    and SB3's ``Monitor`` (return ``r``, length ``l``, time ``t``), so both can wrap it.

    ## Arguments

    ``gym.make("town_gym:TownGym/Town05-v0", **kwargs)`` with the fields of
    :class:`town_gym.config.EnvConfig` as keyword arguments (unknown ones are an error):
    ``towns``, ``route``, ``observation``, ``max_steps``, ``dt``, ``traffic`` (False only),
    ``ego`` (dict or ``EgoParams``), ``camera`` (dict or ``CameraConfig``),
    ``start_lateral_noise``, ``start_heading_noise``, ``start_longitudinal_noise``,
    ``route_commands`` (the next junction's command in the observation,
    :mod:`town_gym.routes.commands`), ``routes`` (``"random"``: routes between random lanes,
    :mod:`town_gym.routes.random_routes`),
    ``traffic_density`` (vehicles per km of lane, default 0: none) and ``pedestrians`` (walkers per
    km of sidewalk, default 0: none; both in ``docs/traffic.md``), ``weather`` (``docs/weather.md``),
    ``state_units`` (``"scaled"`` or ``"raw"``), ``reward_scale``, ``action`` (``"discrete"`` or
    ``"continuous"``), ``action_repeat`` (control steps per ``step``, default 1), plus
    ``render_mode``.
    ``reset(seed=..., options={"town": "Town05", "route": "R2"})`` fixes the episode's town
    (which must be in the pool) and route. The registered ids also carry
    ``max_episode_steps=2000`` (Gymnasium's ``TimeLimit``); for a horizon above 2000 pass both
    ``max_steps=N`` and ``max_episode_steps=N`` to ``gym.make``.

    The env pickles and deep-copies at any time (its renderer is left out and rebuilt on the next
    ``render()``), so ``copy.deepcopy(env)`` and subprocess vector envs work after rendering.

    Registered ids: ``TownGym/Town03-v0`` ... ``TownGym/Town06-v0`` (one town each),
    ``TownGym/SourceTowns-v0`` (Town05, Town06) and ``TownGym/HeldOutTowns-v0`` (Town03, Town04).

    >>> import gymnasium as gym, town_gym
    >>> env = gym.make("TownGym/Town05-v0")
    >>> obs, info = env.reset(seed=0, options={"route": "R0"})
    >>> obs.shape, obs.dtype, info["town"], info["route"]
    ((128, 128, 3), dtype('uint8'), 'Town05', 'R0')

    ## Version History

    * v0: initial version (ego-only; state, camera, birdview and dict observations); options
      ``traffic_density`` and ``pedestrians`` (off by default, ``docs/traffic.md``); the state
      vector scaled by default (``state_units="raw"``: the earlier units), ``reward_scale``,
      ``action="continuous"``.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 20}

    def __init__(
        self, config: EnvConfig | None = None, render_mode: str | None = None, **kwargs: Any
    ) -> None:
        if config is not None and kwargs:
            raise ValueError("pass either config=EnvConfig(...) or keyword arguments, not both")
        self.config: EnvConfig = config if config is not None else make_config(**kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        self.render_mode = render_mode
        self._continuous = self.config.action == "continuous"
        self.action_space: gym.Space = (
            gym.spaces.Box(-1.0, 1.0, CONTINUOUS_SPACE_SHAPE, dtype=np.float32)
            if self._continuous else gym.spaces.Discrete(N_ACTIONS)
        )
        self._reward_scale = float(self.config.reward_scale)
        self._observation = make_observation(self.config.observation, self.config)
        self.observation_space = self._observation.space()
        self.dt = self.config.dt
        # one frame per call of step: a video or the window plays in real time at any dt and repeat
        self.metadata = {**type(self).metadata,
                         "render_fps": max(1, round(1.0 / (self.dt * self.config.action_repeat)))}
        self.params = self.config.ego
        self.tracker = TerminationTracker(self.dt, self.config.max_steps)
        self.metrics = EpisodeMetrics()
        self._towns: dict = {}
        self._refs: dict = {}
        self._structures: dict = {}
        self._monitors: dict = {}
        self._samplers: dict = {}
        self._renderer = None
        self.town = None
        self.route = None
        self.reference: ReferencePath | None = None
        self.ego: EgoState | None = None
        self.vehicles: tuple[EgoState, ...] = ()
        self.path_state: PathState | None = None
        self.lane_state = None
        self.last_control: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._structure_index: StructureIndex | None = None
        self._lanes: LaneMonitor | None = None
        self._touching: frozenset = frozenset()
        self.traffic = None  # town_gym.road_users.traffic.Traffic when traffic or pedestrians are on
        if self.config.traffic_density > 0.0 or self.config.pedestrians > 0.0:
            from town_gym.road_users.pedestrians import Crowd
            from town_gym.road_users.traffic import Traffic

            crowd = Crowd(self.config.pedestrians) if self.config.pedestrians > 0.0 else None
            self.traffic = Traffic(self.config.traffic_density, crowd)
        self._domain_label = -1
        self._town_name: str | None = None
        self.termination: str | None = None  # the last step's termination mode, None while running
        self._needs_reset = True

    # ---- set-up per episode ----------------------------------------------------------------
    def _town(self, name: str):
        town = self._towns.get(name)
        if town is None:
            town = self._towns[name] = _get_town(map_town(name, self.config.map))
            self._structures[name] = StructureIndex(town.structures)
            self._monitors[name] = LaneMonitor(town)
        return town

    def _sampler(self, name: str):
        """The town's random-route sampler (built on first use)."""
        sampler = self._samplers.get(name)
        if sampler is None:
            from town_gym.routes.random_routes import RouteSampler

            sampler = self._samplers[name] = RouteSampler(self._towns[name])
        return sampler

    def _choose(self, options: dict | None) -> tuple[str, str | None]:
        options = {} if options is None else options
        if not isinstance(options, dict):
            raise ValueError(f"options must be a dict with keys among {list(RESET_OPTIONS)}, got {options!r}")
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; valid options: {list(RESET_OPTIONS)}")
        pool = self.config.towns
        town_name = options.get("town")
        if town_name is None:
            town_name = pool[int(self.np_random.integers(len(pool)))] if len(pool) > 1 else pool[0]
        elif town_name not in pool:
            raise ValueError(
                f"town {town_name!r} is not in this env's town pool {list(pool)}; valid towns: {list(pool)}"
            )
        town = self._town(town_name)
        route_name = options.get("route", self.config.route)
        names = sorted(town.routes)
        if route_name is None and self.config.routes == "random":
            return town_name, None  # reset samples one (town_gym.routes.random_routes)
        if route_name is None:
            route_name = names[int(self.np_random.integers(len(names)))]
        elif route_name not in town.routes:
            raise ValueError(f"unknown route {route_name!r} for {town_name}; valid routes: {names}")
        return town_name, route_name

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[Any, dict]:
        """Start an episode (see the class docstring for ``options``)."""
        super().reset(seed=seed)
        town_name, route_name = self._choose(options)
        self.town = self._towns[town_name]
        self._town_name = town_name  # the pool's name (info["town"]), also under config.map="carla"
        if route_name is None:  # routes="random": a new route, so a new reference path
            self.route = self._sampler(town_name).sample(self.np_random)
            route_name = self.route.name
            ref = ReferencePath(self.route)
        else:
            self.route = self.town.routes[route_name]
            key = (town_name, route_name)
            ref = self._refs.get(key)
            if ref is None:
                ref = self._refs[key] = ReferencePath(self.route)
        self.reference = ref
        self._structure_index = self._structures[town_name]
        self._lanes = self._monitors[town_name]
        self._domain_label = domain_label(town_name)
        x, y, yaw = self._start_pose()
        self.ego = initial_state(self.params, x, y, yaw)
        self.path_state = ref.project(self.ego, None, self.dt)
        self.lane_state = self._lanes.reset(self.ego, self.route.lanes[0])
        if self.traffic is not None:  # draws from np_random only when on: the default stream is kept
            self.traffic.reset(self.town, self.ego, self.np_random)
            self.vehicles = self.traffic.road_users
        self._touching = frozenset(self._collisions(self.ego))
        self.last_control = (0.0, 0.0, 0.0)
        self.tracker.reset()
        self.metrics.reset()
        self._needs_reset = False
        self.termination = None
        view = self._view()
        self._observation.reset(view, self.np_random)
        info = {"town": town_name, "route": route_name, "domain_label": self._domain_label,
                "termination": None, "e_head_normalisation": HEADING_NORMALISATION}
        return self._observation.observe(view), info

    def _start_pose(self) -> tuple[float, float, float]:
        """The episode's start pose: the route's, shifted by the configured start noise.

        Each offset is drawn from ``np_random`` only when its noise is non-zero (so the default
        episodes keep their random stream), in the order lateral, heading, longitudinal (so adding
        the longitudinal noise leaves the other two draws of a seed unchanged). The longitudinal
        offset moves the start along the route's first lane (the heading turns with the lane), on
        the part of ``[-n, n]`` that keeps it between ``MIN_START_S`` and the lane's end; the
        lateral offset is then applied across the heading and the heading offset last.
        """
        cfg = self.config
        x, y, yaw = self.route.start
        rng = self.np_random
        lat = float(rng.uniform(-cfg.start_lateral_noise, cfg.start_lateral_noise)) \
            if cfg.start_lateral_noise > 0.0 else 0.0
        head = float(rng.uniform(-cfg.start_heading_noise, cfg.start_heading_noise)) \
            if cfg.start_heading_noise > 0.0 else 0.0
        n = cfg.start_longitudinal_noise
        if n > 0.0:
            lane = self.town.lane(self.route.lanes[0])
            s0, lat0 = (float(v) for v in lane.local_coordinates(np.array([x, y])))
            lo, hi = max(-n, MIN_START_S - s0), min(n, float(lane.length) - s0)
            d = float(rng.uniform(lo, hi)) if hi > lo else 0.0
            px, py = lane.position(s0 + d, lat0)
            x, y = float(px), float(py)
            yaw += wrap_angle(float(lane.heading_at(s0 + d)) - float(lane.heading_at(s0)))
        if lat:
            x, y = x - lat * math.sin(yaw), y + lat * math.cos(yaw)  # + lat: to the left of the heading
        return x, y, yaw + head

    def _view(self) -> StepView:
        """The current step as the observation sees it."""
        return StepView(self.town, self.route, self.ego, self.vehicles, self.path_state, self.reference,
                        self.lane_state, self.last_control, self.tracker.n_slow)

    def _collisions(self, ego: EgoState) -> list:
        hits: list = [("structure", k) for k in self._structure_index.overlapping(
            ego.x, ego.y, ego.yaw, ego.length, ego.width, ego.corners())]
        if self.vehicles:
            lane = self.lane_state.lane if self.lane_state is not None else None
            ex, ey = ego.x, ego.y
            reach = 0.5 * math.hypot(ego.length, ego.width) + 0.01  # the ego's circumcircle (+ 1 cm)
            for other in self.vehicles:
                dx, dy = other.x - ex, other.y - ey
                if not (-8.0 < dx < 8.0 and -8.0 < dy < 8.0):
                    continue
                # boxes whose circumcircles are apart cannot overlap: the exact test only for the others
                r = reach + 0.5 * math.hypot(other.length, other.width)
                if (dx * dx + dy * dy < r * r and boxes_overlap(ego, other)
                        and self.traffic.interacts(lane, other)):
                    hits.append((other.kind, other.id))
        return hits

    # ---- step ------------------------------------------------------------------------------
    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        """Apply one action (an index of the 147, or ``[steer, longitudinal]``) ``action_repeat`` times.

        Each repeat is one sim step of 0.05 s.
        """
        if self._needs_reset:
            raise RuntimeError("call reset() before step() (the episode has ended or never started)")
        control = continuous_to_control(action) if self._continuous else _CONTROLS[validate_action(action)]
        reward, info, terminated, truncated = self._control_step(control)
        for _ in range(self.config.action_repeat - 1):
            if terminated or truncated:
                break
            r, later, terminated, truncated = self._control_step(control)
            reward += r
            # the events and increments of the held steps add up; the state is the last step's
            later["reward_terms"] = {k: v + later["reward_terms"][k] for k, v in info["reward_terms"].items()}
            for key in ("delta_progress", "n_invasions", "n_collisions"):
                later[key] += info[key]
            info = later
        obs = self._observation.observe(self._view())
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, info

    def _control_step(self, control: tuple[float, float, float]) -> tuple[float, dict, bool, bool]:
        """Advance the world by one control step of ``dt`` under ``control``; no observation."""
        steer, throttle, brake = control
        prev = self.ego
        ego = dynamics_step(self.params, prev, steer, throttle, brake, self.dt)
        self.ego = ego
        self.last_control = control
        prev_progress = self.path_state.progress
        ps = self.reference.project(ego, self.path_state.index, self.dt)
        self.path_state = ps
        n_inv = self._lanes.update(ego)
        lane = self._lanes.state
        self.lane_state = lane
        if self.traffic is not None:
            self.traffic.step(ego, self.dt)
            self.vehicles = self.traffic.road_users
        touching = self._touching
        if self._structure_index or self.vehicles:
            now = frozenset(self._collisions(ego))
            n_col = len(now - touching)
            self._touching = now
        else:
            n_col = 0
        goal = ps.goal_distance < GOAL_RADIUS
        overshoot = ps.progress > self.reference.goal_progress + OVERSHOOT_MARGIN
        speed_kmh = ego.speed * KMH
        mode, truncated = self.tracker.update(
            off_road=lane.off_road, wrong_lane=lane.wrong_lane, speed_kmh=speed_kmh,
            n_collisions=n_col, goal=goal, overshoot=overshoot,
        )
        dp = ps.progress - prev_progress
        q = RewardInputs(dp, ps.distance, ps.e_head, ps.v_par, ps.v_perp, lane.wrong_lane, lane.off_road,
                         n_inv, n_col, goal, speed_kmh, self.tracker.n_slow)
        terms = reward_terms(q, self.dt)
        paper_reward = total(terms)
        if self._reward_scale != 1.0:
            terms = {k: v * self._reward_scale for k, v in terms.items()}
        reward = total(terms)
        terminated = mode is not None and not truncated
        self.termination = mode
        step_dist = math.hypot(ego.x - prev.x, ego.y - prev.y)
        self.metrics.add(step_dist, ps.distance, abs(ps.heading_error), ego.speed, n_inv, n_col, paper_reward)
        info = {
            "town": self._town_name, "route": self.route.name, "domain_label": self._domain_label,
            "termination": mode, "reward_terms": terms,
            "progress": ps.progress, "delta_progress": dp, "d_lat": ps.distance, "lateral_offset": ps.lateral,
            "heading_error": ps.heading_error, "e_head": ps.e_head,
            "e_head_normalisation": HEADING_NORMALISATION,
            "v_par": ps.v_par, "v_perp": ps.v_perp, "speed_kmh": speed_kmh,
            "wrong_lane": lane.wrong_lane, "off_road": lane.off_road, "n_invasions": n_inv,
            "n_collisions": n_col, "goal": goal, "goal_distance": ps.goal_distance,
            "n_slow": self.tracker.n_slow, "step": self.tracker.t,
        }
        if mode is not None:
            self._needs_reset = True
            ep = self.metrics.summary(mode, self._town_name, self.route.name)
            info["episode_metrics"] = ep
        return reward, info, terminated, truncated

    def episode_summary(self, termination: str = "timeout") -> dict:
        """The running episode's metrics (``info["episode_metrics"]``) as if it ended now, by ``termination``.

        :class:`EpisodeEndMetrics` calls it when a wrapper (Gymnasium's ``TimeLimit``) ends the
        episode before the env does.
        """
        if self.route is None:
            raise RuntimeError("episode_summary() before reset(): call env.reset() first")
        return self.metrics.summary(termination, self._town_name, self.route.name)

    # ---- pickling ----------------------------------------------------------------------------
    def __getstate__(self) -> dict:
        """The env's state without its renderer (a font, a pygame window): rebuilt on the next render."""
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state

    # ---- rendering -------------------------------------------------------------------------
    def render(self) -> Any:
        """Render through :func:`town_gym.views.render.make_renderer`."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if self._renderer is None:
            # imported here: the renderer loads PIL and the camera kernels, which a state env never needs
            from town_gym.views.render import make_renderer

            self._renderer = make_renderer(self)
        return self._renderer.render(self)

    def close(self) -> None:
        """Release the renderer, if any."""
        if self._renderer is not None and hasattr(self._renderer, "close"):
            self._renderer.close()
        self._renderer = None


class EpisodeEndMetrics(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Put ``info["episode_metrics"]`` (and ``termination="timeout"``) on a step that a wrapper truncated.

    ``gym.make(id, max_episode_steps=N)`` wraps the env in Gymnasium's ``TimeLimit``, which ends
    the episode at step ``N`` without the env knowing. The registered ids add this wrapper outside
    it (``EnvSpec.additional_wrappers``), so the metrics are present however the episode ends. A
    step the env itself ended passes through unchanged.
    """

    def __init__(self, env: gym.Env) -> None:
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        """Step the env; on a wrapper's truncation add the episode's metrics to ``info``."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        if (terminated or truncated) and "episode_metrics" not in info:
            info = dict(info)
            if info.get("termination") is None:
                info["termination"] = "timeout"
            info["episode_metrics"] = self.env.unwrapped.episode_summary(info["termination"])
        return obs, reward, terminated, truncated, info
