"""Environment configuration: one frozen dataclass, built by a function that rejects unknown keys.

``gym.make("town_gym:TownGym/Town05-v0", **kwargs)`` passes its keyword arguments through
:func:`make_config`, so a typo is an error, never a silent default.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from town_gym.routes import ROUTE_NAMES
from town_gym.task.termination import MAX_STEPS
from town_gym.towns import DOMAIN_LABELS, TOWN_NAMES
from town_gym.towns.opendrive import CARLA_TOWN_NAMES
from town_gym.vehicle.actions import ACTION_KINDS
from town_gym.vehicle.dynamics import EgoParams
from town_gym.views.camera.config import CameraConfig, make_camera_config
from town_gym.views.camera.weather import check_weather
from town_gym.views.state_observation import check_state_units

POOL_TOWNS: tuple[str, ...] = TOWN_NAMES + CARLA_TOWN_NAMES
"""Every name an env's town pool may hold: the built-in towns and the real ``CarlaTown01`` ... ``07``."""
MAPS: tuple[str, ...] = ("builtin", "carla")
"""Values of :attr:`EnvConfig.map`."""
ROUTE_MODES: tuple[str, ...] = ("fixed", "random")
"""Values of ``EnvConfig.routes``."""


def domain_label(town: str) -> int:
    """The town-adversarial domain label: 0 Town05, 1 Town06 (built-in or real), -1 for a held-out town."""
    return DOMAIN_LABELS.get(town.removeprefix("Carla"), -1)


def map_town(town: str, map_name: str) -> str:
    """The town an env loads for pool name ``town`` under :attr:`EnvConfig.map` ``map_name``.

    ``"carla"`` turns a built-in name (``"Town05"``) into its real town (``"CarlaTown05"``);
    every other name, and every name under ``"builtin"``, is kept.
    """
    if map_name == "carla" and town in TOWN_NAMES:
        return f"Carla{town}"
    return town


@dataclass(frozen=True)
class EnvConfig:
    """Settings of a :class:`town_gym.env.TownDrivingEnv`.

    Attributes:
        towns: the town pool; ``reset`` samples a town uniformly from it (one town: always that one).
            A reset option may only pick a town inside the pool.
        route: a fixed route name (``"R0"`` ... ``"R5"``) or ``None`` to sample one uniformly at
            each reset.
        observation: name of the observation type (see ``town_gym.views.observations.OBSERVATION_TYPES``):
            ``"camera"`` (default, the paper's 128 x 128 front RGB camera), ``"state"`` (privileged
            vector), ``"birdview"`` or ``"dict"`` (camera + state).
        max_steps: truncation horizon, control steps (the paper: ``termination.MAX_STEPS``, 2000).
        dt: control step, s (the paper: 0.05, 20 Hz).
        ego: the ego car's physical parameters.
        camera: front-camera and bird's-eye-view settings (used by the image observations).
        start_lateral_noise: half-width of a uniform lateral offset of the start pose from the
            route's start, m (0 to 0.7, which keeps the car inside its 3.5 m lane). Default 0: the
            paper's fixed start poses.
        start_heading_noise: half-width of a uniform heading offset of the start pose, rad
            (0 to 0.3). Drawn, like the lateral offset, from the env's seeded ``np_random``, and
            only when non-zero, so the default episodes do not change.
        start_longitudinal_noise: half-width of a uniform offset of the start along the route's
            first lane, m (0 to 5; the heading turns with the lane). The draw is restricted to
            the part of ``[-n, n]`` that keeps the start on that lane and at least
            ``town_gym.routes.MIN_START_S`` (2 m) after its beginning, so a start shifted backwards
            never leaves the lane. Seeded and drawn only when non-zero, like the other two.
        route_commands: add the route's next high-level command (follow lane, left, right,
            straight at the next junction) and the distance to it, m, to the observation
            (:mod:`town_gym.routes.commands`). Default False: the paper's observations.
        routes: ``"fixed"`` (default: the town's routes R0-R5) or ``"random"``: a reset without a
            ``route`` option samples a route between random lanes of the town, reachable and
            within the route files' length and turn rules (:mod:`town_gym.routes.random_routes`),
            drawn from the seeded ``np_random``. A ``route`` reset option still picks R0-R5.
        weather: camera weather and lighting preset (``town_gym.views.camera.weather.WEATHERS``:
            ``clear_noon`` (default, the paper's), ``cloudy``, ``wet``, ``sunset``, ``fog``,
            ``night``), or ``"random"`` for one preset per episode drawn from the reset seed. The
            per-episode randomisation of the town styles is ``camera.randomize_style``.
            See ``docs/weather.md``.
        traffic_density: other vehicles, per km of lane near the ego (0 to 60; default 0: none,
            the paper's ego-only runs). See :mod:`town_gym.road_users.traffic` and ``docs/traffic.md``.
        pedestrians: walkers on the sidewalks, per km of sidewalk near the ego (0 to 200; default
            0: none). See :mod:`town_gym.road_users.pedestrians`.
        map: which geometry the town names ``Town03`` ... ``Town06`` load: ``"carla"`` (default:
            CARLA's real towns from their OpenDRIVE files, ``Town05`` loads ``CarlaTown05``;
            :func:`map_town`) or ``"builtin"`` (the hand-built look-alikes of earlier versions).
            The pool, the reset options and ``info["town"]`` keep the names, so the paper's
            protocol and split read the same on either map (``--set env.map=builtin``). A
            ``CarlaTownNN`` name is always the real town.
        state_units: units of the ``state`` observation (also inside ``dict``): ``"scaled"``
            (default: each entry divided by a fixed scale to about unit range,
            ``town_gym.views.state_observation.STATE_SCALES``) or ``"raw"`` (the paper's m, m/s, 1/m).
        reward_scale: factor on the reward ``step`` returns and on ``info["reward_terms"]``
            (positive; default 1: the paper's units). The raw quantities in ``info`` and
            ``info["episode_metrics"]["return"]`` stay in the paper's units.
        action: ``"discrete"`` (default, the paper's ``Discrete(147)`` table) or ``"continuous"``
            (``Box(-1, 1, (2,))``: steer, and throttle (+) / brake (-); :mod:`town_gym.vehicle.actions`).
        action_repeat: control steps of ``dt`` each ``step`` holds its action for (1 to 20;
            default 1: the paper's 20 Hz). The reward and its terms, the delta progress and the
            new lane-invasion and collision counts in ``info`` are summed over them, the other
            ``info`` entries and the observation come from the last one, and the repeat stops at
            the step that ends the episode. ``max_steps`` and every timer of the terminations
            stay in control steps (seconds of driving), so an episode is at most
            ``ceil(max_steps / action_repeat)`` calls of ``step``. At 20 Hz a car at 5 km/h
            moves 7 cm a step; a Dreamer on the 64 x 64 camera first drove with 4
            (``docs/dreamer.md``, "Camera driving check").

    The evaluation protocol of ``town-gym`` turns the three start noises on (``cli.protocol.START_NOISE``);
    a plain ``gym.make`` keeps the paper's fixed start poses.
    """

    towns: tuple[str, ...] = ("Town05",)
    route: str | None = None
    observation: str = "camera"
    max_steps: int = MAX_STEPS
    dt: float = 0.05
    ego: EgoParams = field(default_factory=EgoParams)
    camera: CameraConfig = field(default_factory=CameraConfig)
    start_lateral_noise: float = 0.0
    start_heading_noise: float = 0.0
    start_longitudinal_noise: float = 0.0
    # beyond the paper: route-conditioned driving (off by default)
    route_commands: bool = False
    routes: str = "fixed"
    weather: str = "clear_noon"
    traffic_density: float = 0.0
    pedestrians: float = 0.0
    map: str = "carla"
    state_units: str = "scaled"
    reward_scale: float = 1.0
    action: str = "discrete"
    action_repeat: int = 1

    def __post_init__(self) -> None:
        check_weather(self.weather)
        if not self.towns:
            raise ValueError(f"towns must name at least one of {list(POOL_TOWNS)}")
        bad = [t for t in self.towns if t not in POOL_TOWNS]
        if bad:
            raise ValueError(f"unknown town(s) {bad}; valid towns: {list(POOL_TOWNS)}")
        if len(set(self.towns)) != len(self.towns):
            raise ValueError(f"towns lists a town twice: {list(self.towns)}")
        if self.route is not None and self.route not in ROUTE_NAMES:
            raise ValueError(f"unknown route {self.route!r}; valid routes: {list(ROUTE_NAMES)} or None")
        if not isinstance(self.max_steps, int) or isinstance(self.max_steps, bool) or self.max_steps < 1:
            raise ValueError(f"max_steps must be a positive int, got {self.max_steps!r}")
        if not (isinstance(self.dt, (int, float)) and 0.0 < self.dt <= 1.0):
            raise ValueError(f"dt must be a step length in (0, 1] s, got {self.dt!r}")
        if self.map not in MAPS:
            raise ValueError(f"unknown map {self.map!r}; valid maps: {list(MAPS)}")
        check_state_units(self.state_units)
        if (isinstance(self.reward_scale, bool) or not isinstance(self.reward_scale, (int, float))
                or not 0.0 < self.reward_scale < float("inf")):
            raise ValueError(
                f"reward_scale must be a positive number (1: the paper's units), got {self.reward_scale!r}"
            )
        if (not isinstance(self.action_repeat, int) or isinstance(self.action_repeat, bool)
                or not 1 <= self.action_repeat <= 20):
            raise ValueError(
                f"action_repeat must be an int in [1, 20] control steps (1: the paper's 20 Hz), "
                f"got {self.action_repeat!r}"
            )
        if self.action not in ACTION_KINDS:
            raise ValueError(f"action must be one of {list(ACTION_KINDS)}, got {self.action!r}")
        if not isinstance(self.observation, str):
            raise ValueError(f"observation must be a name (str), got {self.observation!r}")
        if not isinstance(self.ego, EgoParams):
            raise ValueError("ego must be an EgoParams (or a dict of its fields passed to make_config)")
        if not isinstance(self.camera, CameraConfig):
            raise ValueError("camera must be a CameraConfig (or a dict of its fields passed to make_config)")
        for name, hi, unit in (("start_lateral_noise", 0.7, "m"), ("start_heading_noise", 0.3, "rad"),
                               ("start_longitudinal_noise", 5.0, "m")):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 <= v <= hi:
                raise ValueError(f"{name} must be a number in [0, {hi}] {unit}, got {v!r}")
        if not isinstance(self.route_commands, bool):
            raise ValueError(f"route_commands must be true or false, got {self.route_commands!r}")
        if self.routes not in ROUTE_MODES:
            raise ValueError(f"routes must be one of {list(ROUTE_MODES)}, got {self.routes!r}")
        if self.routes == "random" and self.route is not None:
            raise ValueError(
                f"route={self.route!r} fixes one route, routes='random' samples them: leave route unset"
            )
        for name, hi, unit in (("traffic_density", 60.0, "vehicles per km of lane"),
                               ("pedestrians", 200.0, "walkers per km of sidewalk")):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 <= v <= hi:
                raise ValueError(f"{name} must be a number in [0, {hi}] ({unit}; 0 turns it off), got {v!r}")


def make_ego_params(**kwargs: Any) -> EgoParams:
    """Build :class:`EgoParams`, rejecting unknown keys (the message lists the valid ones)."""
    valid = [f.name for f in fields(EgoParams)]
    unknown = sorted(set(kwargs) - set(valid))
    if unknown:
        raise ValueError(f"unknown ego parameter(s) {unknown}; valid keys: {', '.join(valid)}")
    return EgoParams(**kwargs)


def make_config(**kwargs: Any) -> EnvConfig:
    """Build an :class:`EnvConfig`, rejecting unknown keys.

    An old config's ``traffic=False`` (a removed field that only ever accepted false values; other
    vehicles are ``traffic_density``) is dropped as the no-op it was, so a run folder or a script
    written then still loads.

    Args:
        **kwargs: fields of :class:`EnvConfig`. ``towns`` may be one name or a sequence of names;
            ``ego`` and ``camera`` may be dicts of their fields.

    Returns:
        The frozen config.

    Raises:
        ValueError: for an unknown key (the message lists the valid ones) or an invalid value.
    """
    traffic = kwargs.pop("traffic", False)
    if traffic:
        raise ValueError(
            f"traffic={traffic!r} is not a setting (the default is ego-only, as the paper's runs): other "
            "vehicles are traffic_density (vehicles per km of lane, e.g. 10); drop traffic"
        )
    valid = [f.name for f in fields(EnvConfig)]
    unknown = sorted(set(kwargs) - set(valid))
    if unknown:
        raise ValueError(f"unknown env config key(s) {unknown}; valid keys: {', '.join(valid)}")
    if "towns" in kwargs:
        towns = kwargs["towns"]
        if not isinstance(towns, (str, list, tuple)):
            raise ValueError(f"towns must be a town name or a sequence of names, got {towns!r}")
        kwargs["towns"] = (towns,) if isinstance(towns, str) else tuple(towns)
    if isinstance(kwargs.get("ego"), Mapping):
        kwargs["ego"] = make_ego_params(**kwargs["ego"])
    if isinstance(kwargs.get("camera"), Mapping):
        kwargs["camera"] = make_camera_config(**kwargs["camera"])
    return EnvConfig(**kwargs)
