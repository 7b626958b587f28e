"""Image observations: ``camera`` (the paper's front RGB camera), ``birdview`` and ``dict``.

Each is built by a factory that takes the env's ``EnvConfig`` (see
``town_gym/views/observations.py``; it reads the fields :class:`CameraSettings` names, ``dict`` also
the state's) and follows the ``Observation`` protocol (it reads a
:class:`town_gym.views.step_view.StepView`). The town raster is loaded
from the disk cache (built on first use) when an episode starts in a town not seen before; the
renderers are then pure functions of the pose.

==========  =======================================================================  ===========
name        space                                                                    contents
==========  =======================================================================  ===========
camera      ``Box(0, 255, (H, W, 3), uint8)``, default 128 x 128                     front camera
birdview    ``Box(0, 255, (h, w, 3), uint8)``                                        top-down, ego-centred
dict        ``Dict(camera=..., state=...)``                                          camera + privileged state
==========  =======================================================================  ===========
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

import gymnasium as gym
import numpy as np

from town_gym.views.camera.config import CameraConfig
from town_gym.views.camera.raster import RasterParams, TownRaster, load_or_build_raster
from town_gym.views.camera.renderer import (
    BOX_COLUMNS,
    VEHICLE_HEIGHT,
    BirdviewRenderer,
    CameraRenderer,
    SceneGeometry,
)
from town_gym.views.camera.style import Style, randomize_style, town_style
from town_gym.views.camera.weather import RANDOM_WEATHER, WEATHERS, Weather, apply_weather, get_weather
from town_gym.views.state_observation import StateObservation, StateSettings

if TYPE_CHECKING:  # pragma: no cover
    from town_gym.views.step_view import StepView


class CameraSettings(Protocol):
    """What the image observations read of the env's config (an ``EnvConfig``)."""

    @property
    def camera(self) -> CameraConfig:
        """The camera's settings."""
        ...

    @property
    def weather(self) -> str:
        """A weather preset's name, or ``"random"`` (drawn per episode)."""
        ...


class DictSettings(CameraSettings, StateSettings, Protocol):
    """What the ``dict`` observation reads: the camera's fields and the state's."""


def vehicle_array(vehicles: Any) -> np.ndarray:
    """Road users as the renderers' ``(N, 7)`` box array (:data:`town_gym.views.camera.renderer.BOX_COLUMNS`).

    Each object needs ``x``, ``y`` (m), ``yaw`` (rad), ``length`` and ``width`` (m), as an
    ``EgoState``; an optional ``height`` (m, default ``VEHICLE_HEIGHT``) and ``color`` (``0xRRGGBB``
    int, default -1: the style's vehicle colour of its row) draw pedestrians, trucks or fixed colours.
    """
    if not vehicles:
        return np.zeros((0, len(BOX_COLUMNS)), dtype=np.float64)
    return np.array(
        [
            [v.x, v.y, v.yaw, v.length, v.width, getattr(v, "height", VEHICLE_HEIGHT),
             getattr(v, "color", -1)]
            for v in vehicles
        ],
        dtype=np.float64,
    )


class TownAssets:
    """Per-town raster and structure geometry, loaded once per town and kept for the object's life.

    Args:
        cfg: camera config (its ``raster_resolution``).
    """

    def __init__(self, cfg: CameraConfig) -> None:
        self.params = RasterParams(resolution=cfg.raster_resolution)
        self._towns: dict[str, tuple[Any, TownRaster, SceneGeometry]] = {}

    def get(self, town: Any) -> tuple[TownRaster, SceneGeometry]:
        """The raster and the packed structure geometry of ``town``."""
        hit = self._towns.get(town.name)
        if hit is None or hit[0] is not town:
            hit = (town, load_or_build_raster(town, self.params), SceneGeometry(town))
            self._towns[town.name] = hit
        return hit[1], hit[2]


def episode_rng(rng: np.random.Generator | None) -> np.random.Generator:
    """A child of the env's seeded generator for an episode's appearance draws.

    It is spawned from the generator's seed sequence (``Generator.spawn``), which draws nothing
    from the env's own stream: turning a randomisation on changes no route, town or start pose.
    """
    if rng is None:
        raise ValueError("appearance randomisation needs the env's random generator: reset the env first")
    return rng.spawn(1)[0]


def episode_style(
    cfg: CameraConfig, town_name: str, rng: np.random.Generator | None, weather: Weather | None = None
) -> Style:
    """The style of an episode: the town's, under ``weather``, then randomised when asked.

    ``rng`` (the episode's child generator, :func:`episode_rng`) is read when ``cfg.randomize_style``.
    """
    style = town_style(town_name)
    if weather is not None:
        style = apply_weather(style, weather)
    if cfg.randomize_style:
        if rng is None:
            raise ValueError("randomize_style needs the environment's random generator (reset with a seed)")
        style = randomize_style(style, rng, cfg.style_jitter)
    return style


class CameraObservation:
    """The front RGB camera (``"camera"``): ``Box(0, 255, (H, W, 3), uint8)``, channel-last.

    Mounted ``cfg.x`` m ahead of the car's centre and ``cfg.z`` m high, pitched ``cfg.pitch_deg``,
    ``cfg.hfov_deg`` horizontal field of view (defaults: the paper's 1.5 m, 1.6 m, -5 deg, 110 deg,
    128 x 128). See :mod:`town_gym.views.camera.renderer` for what it shows. ``config.weather`` picks
    the weather (``docs/weather.md``); ``weather`` holds the current episode's.

    Args:
        config: the environment's config (reads ``config.camera`` and ``config.weather``).
    """

    def __init__(self, config: CameraSettings) -> None:
        self.cfg: CameraConfig = config.camera
        self._random_weather = config.weather == RANDOM_WEATHER
        fixed = "clear_noon" if self._random_weather else config.weather
        self.weather: Weather = get_weather(fixed)  # drawn at each reset when random
        self._space = gym.spaces.Box(0, 255, (self.cfg.height, self.cfg.width, 3), dtype=np.uint8)
        self._assets = TownAssets(self.cfg)
        self._renderers: dict[tuple[str, str], CameraRenderer] = {}
        self.renderer: CameraRenderer | None = None

    def space(self) -> gym.Space:
        """``Box(0, 255, (H, W, 3), uint8)``."""
        return self._space

    def reset(self, view: StepView, rng: np.random.Generator) -> None:
        """Load the town's raster (first time only) and pick the episode's weather and style.

        Both are drawn, when random, from a child of ``rng`` (:func:`episode_rng`).
        """
        town = view.town
        child = episode_rng(rng) if self.cfg.randomize_style or self._random_weather else None
        if self._random_weather:
            names = list(WEATHERS)
            self.weather = WEATHERS[names[int(child.integers(len(names)))]]
        if self.cfg.randomize_style:
            raster, scene = self._assets.get(town)
            style = episode_style(self.cfg, town.name, child, self.weather)
            self.renderer = CameraRenderer(town, raster, self.cfg, style, scene, self.weather)
            return
        key = (town.name, self.weather.name)
        renderer = self._renderers.get(key)
        if renderer is None or renderer.town is not town:
            raster, scene = self._assets.get(town)
            style = episode_style(self.cfg, town.name, None, self.weather)
            renderer = CameraRenderer(town, raster, self.cfg, style, scene, self.weather)
            self._renderers[key] = renderer
        self.renderer = renderer

    def observe(self, view: StepView) -> np.ndarray:
        """The camera image of the step ``view`` describes (a new array)."""
        if self.renderer is None:
            raise RuntimeError("CameraObservation.observe() before reset(): call env.reset() first")
        ego = view.ego
        return self.renderer.render(ego.x, ego.y, ego.yaw, vehicle_array(view.vehicles))


class BirdviewObservation:
    """Ego-centred, ego-rotated top-down RGB (``"birdview"``): road, markings, scenery footprints, vehicles.

    Forward is up, the car's left is the image's left; size and scale come from
    ``cfg.birdview_width``, ``cfg.birdview_height`` (px) and ``cfg.birdview_resolution`` (m/px).

    Args:
        config: the environment's config (reads ``config.camera``).
    """

    def __init__(self, config: CameraSettings) -> None:
        self.cfg: CameraConfig = config.camera
        self._space = gym.spaces.Box(
            0, 255, (self.cfg.birdview_height, self.cfg.birdview_width, 3), dtype=np.uint8
        )
        self._assets = TownAssets(self.cfg)
        self.renderer: BirdviewRenderer | None = None

    def space(self) -> gym.Space:
        """``Box(0, 255, (h, w, 3), uint8)``."""
        return self._space

    def reset(self, view: StepView, rng: np.random.Generator) -> None:
        """Load the town's raster (first time only) and pick the episode's style (from ``rng``)."""
        raster, _ = self._assets.get(view.town)
        # the top-down view is a map: it has the town's colours (randomised or not), no weather
        child = episode_rng(rng) if self.cfg.randomize_style else None
        style = episode_style(self.cfg, view.town.name, child)
        self.renderer = BirdviewRenderer(raster, self.cfg, style)

    def observe(self, view: StepView) -> np.ndarray:
        """The top-down image of the step ``view`` describes (a new array)."""
        if self.renderer is None:
            raise RuntimeError("BirdviewObservation.observe() before reset(): call env.reset() first")
        ego = view.ego
        others = vehicle_array(view.vehicles)
        return self.renderer.render(ego.x, ego.y, ego.yaw, ego.length, ego.width, others)


class DictObservation:
    """``{"camera": camera image, "state": privileged state vector}`` (``"dict"``).

    Args:
        config: the environment's config.
    """

    def __init__(self, config: DictSettings) -> None:
        self.camera = CameraObservation(config)
        self.state = StateObservation(config)
        self._space = gym.spaces.Dict({"camera": self.camera.space(), "state": self.state.space()})

    def space(self) -> gym.Space:
        """``Dict(camera=Box(...uint8), state=Box(...float32))``."""
        return self._space

    def reset(self, view: StepView, rng: np.random.Generator) -> None:
        """Reset both parts."""
        self.camera.reset(view, rng)
        self.state.reset(view, rng)

    def observe(self, view: StepView) -> dict[str, np.ndarray]:
        """Both parts of the step ``view`` describes."""
        return {"camera": self.camera.observe(view), "state": self.state.observe(view)}
