"""Human and ``rgb_array`` rendering of a :class:`town_gym.env.TownDrivingEnv`.

A frame (640 x 360 RGB) shows a chase camera behind the ego car (the car drawn as a box), the
agent's front camera (with the env's camera config and ``env.weather``, in the town's base style
even when the observation randomises the style), an ego-centred top-down view and one line of live metrics:
speed, route progress, last step reward, episode return, and whether the episode has ended
(``env.termination``: the mode that ended it, or "running").
``render_mode="rgb_array"`` returns the frame (``gymnasium.wrappers.RecordVideo`` writes it to
a video at the env's ``metadata["render_fps"]``); ``render_mode="human"`` shows it in a pygame
window (pygame is imported only then, and only its display and font modules are initialised:
:func:`init_pygame_display`, no audio). With no display (no ``DISPLAY`` or ``WAYLAND_DISPLAY`` on
Linux) human mode renders offscreen and says so once, in a warning.

:func:`overview_frame` draws a large top-down view around the ego (forward up) with every road user (the
ego green, vehicles in the style's colours, pedestrians as small squares): ``docs/images`` shows
traffic with it.

The town map PNGs with the labelled routes are made by :mod:`town_gym.views.map_plot`.
"""

from __future__ import annotations

import os
import sys
from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from town_gym.views.camera.observation import TownAssets, episode_style, vehicle_array
from town_gym.views.camera.renderer import BirdviewRenderer, CameraRenderer
from town_gym.views.camera.weather import RANDOM_WEATHER, WEATHERS, get_weather

FRAME_WIDTH, FRAME_HEIGHT = 640, 360
_CHASE = (448, 336)  # width, height of the chase view
_SIDE = 192  # width of the right column (camera above, top-down below)


OFFSCREEN_DRIVERS = ("offscreen", "dummy")
"""SDL video drivers that show nothing."""


def _no_display() -> bool:
    """Linux without an X or Wayland display, and no SDL video driver chosen by the caller."""
    env = os.environ
    return (sys.platform.startswith("linux") and not env.get("DISPLAY") and not env.get("WAYLAND_DISPLAY")
            and not env.get("SDL_VIDEODRIVER"))


def init_pygame_display() -> bool:
    """Initialise pygame's display and font modules only (``pygame.init()`` also opens audio).

    Without a display SDL is pointed at its ``offscreen`` driver for the initialisation (so it
    does not probe Wayland and print an ``XDG_RUNTIME_DIR`` error); the process environment is
    restored afterwards.

    Returns:
        True when the window is shown on a display, False when it renders offscreen.
    """
    import pygame

    if not pygame.display.get_init():
        if _no_display():
            os.environ["SDL_VIDEODRIVER"] = "offscreen"
            try:
                pygame.display.init()
            finally:
                del os.environ["SDL_VIDEODRIVER"]
        else:
            pygame.display.init()
    if not pygame.font.get_init():
        pygame.font.init()
    return pygame.display.get_driver() not in OFFSCREEN_DRIVERS


def _resize(img: np.ndarray, width: int, height: int) -> np.ndarray:
    return np.asarray(Image.fromarray(img).resize((width, height), Image.BILINEAR))


class EnvRenderer:
    """Composes the frames of ``env.render()``.

    Args:
        render_mode: ``"rgb_array"`` or ``"human"``.
        fps: frame rate of the human window, frames/s (the env's ``metadata["render_fps"]``).
    """

    def __init__(self, render_mode: str, fps: int = 20) -> None:
        if render_mode not in ("rgb_array", "human"):
            raise ValueError(f"render_mode must be 'rgb_array' or 'human', got {render_mode!r}")
        self.render_mode = render_mode
        self.fps = fps
        self._assets: TownAssets | None = None
        self._town: Any = None
        self._views: tuple[CameraRenderer, CameraRenderer, BirdviewRenderer] | None = None
        self._font: Any = None  # PIL's default font, loaded on the first frame
        self._window: Any = None
        self._clock: Any = None
        self._last_step = -1
        self._last_return = 0.0
        self._last_reward = 0.0

    def _setup(self, env: Any) -> None:
        cam_cfg = env.config.camera
        if self._assets is None:
            self._assets = TownAssets(cam_cfg)
        raster, scene = self._assets.get(env.town)
        # the env's weather (clear_noon when it is drawn per episode), without style randomisation
        name = env.config.weather
        weather = WEATHERS["clear_noon"] if name == RANDOM_WEATHER else get_weather(name)
        style = episode_style(replace(cam_cfg, randomize_style=False), env.town.name, None, weather)
        chase_cfg = replace(
            cam_cfg,
            x=-9.0,
            y=0.0,
            z=4.2,
            pitch_deg=-14.0,
            hfov_deg=80.0,
            width=_CHASE[0],
            height=_CHASE[1],
            supersample=1,
        )
        self._views = (
            CameraRenderer(env.town, raster, chase_cfg, style, scene, weather),
            CameraRenderer(env.town, raster, cam_cfg, style, scene, weather),
            BirdviewRenderer(raster, cam_cfg, style, width=_SIDE, height=_CHASE[1] - _SIDE, resolution=0.35),
        )
        self._town = env.town

    def metrics_line(self, env: Any) -> str:
        """The text line of live metrics."""
        ego, ps = env.ego, env.path_state
        length = env.reference.length if getattr(env, "reference", None) is not None else float("nan")
        steps, ret = env.metrics.steps, env.metrics.ret
        if steps > self._last_step:  # one call of step: one control step, or action_repeat of them
            self._last_reward = ret - self._last_return
        elif steps == 0:
            self._last_reward = 0.0
        self._last_step, self._last_return = steps, ret
        term = env.termination or "running"
        return (
            f"{env.town.name} {env.route.name}  t {steps * env.dt:5.1f} s  "
            f"speed {ego.speed * 3.6:5.1f} km/h  "
            f"progress {ps.progress:6.1f}/{length:.0f} m  reward {self._last_reward:+6.3f}  "
            f"return {ret:+7.2f}  {term}"
        )

    def frame(self, env: Any) -> np.ndarray:
        """Compose the current frame, ``(360, 640, 3)`` uint8."""
        if env.town is None or env.ego is None:
            raise RuntimeError("render() before reset(): call env.reset() first")
        if self._views is None or self._town is not env.town:
            self._setup(env)
        chase, agent, top = self._views
        ego = env.ego
        others = vehicle_array(env.vehicles)
        me = vehicle_array([ego])
        frame = np.zeros((FRAME_HEIGHT, FRAME_WIDTH, 3), dtype=np.uint8)
        frame[: _CHASE[1], : _CHASE[0]] = chase.render(ego.x, ego.y, ego.yaw, np.concatenate([me, others]))
        cam = agent.render(ego.x, ego.y, ego.yaw, others)
        frame[:_SIDE, _CHASE[0] :] = _resize(cam, _SIDE, _SIDE)
        frame[_SIDE : _CHASE[1], _CHASE[0] :] = top.render(
            ego.x, ego.y, ego.yaw, ego.length, ego.width, others
        )
        if self._font is None:
            self._font = ImageFont.load_default()
        img = Image.fromarray(frame)
        draw = ImageDraw.Draw(img)
        draw.rectangle([0, _CHASE[1], FRAME_WIDTH, FRAME_HEIGHT], fill=(20, 20, 24))
        draw.text((6, _CHASE[1] + 6), self.metrics_line(env), fill=(235, 235, 235), font=self._font)
        draw.text((_CHASE[0] + 4, 3), "camera", fill=(255, 255, 255), font=self._font)
        return np.asarray(img)

    def render(self, env: Any) -> np.ndarray | None:
        """``rgb_array``: return the frame; ``human``: show it in the window and return None."""
        frame = self.frame(env)
        if self.render_mode == "rgb_array":
            return frame
        try:
            import pygame
        except ImportError as err:  # pragma: no cover - pygame ships with highway-env
            raise ImportError("render_mode='human' needs pygame: pip install pygame-ce") from err
        if self._window is None:
            if not init_pygame_display():
                gym.logger.warn(
                    "render_mode='human' found no display: the window is rendered offscreen and not shown "
                    f"(SDL video driver {pygame.display.get_driver()!r}); use render_mode='rgb_array' for "
                    "frames, or run where DISPLAY is set"
                )
            pygame.display.set_caption("town-gym")
            self._window = pygame.display.set_mode((FRAME_WIDTH, FRAME_HEIGHT))
            self._clock = pygame.time.Clock()
        for event in pygame.event.get():
            if event.type == pygame.QUIT:
                self.close()
                return None
        surf = pygame.surfarray.make_surface(np.ascontiguousarray(frame.transpose(1, 0, 2)))
        self._window.blit(surf, (0, 0))
        pygame.display.flip()
        self._clock.tick(self.fps)
        return None

    def close(self) -> None:
        """Close the window, if any."""
        if self._window is not None:
            import pygame

            pygame.display.quit()
            self._window = None


def overview_frame(env: Any, width: int = 720, height: int = 720, resolution: float = 0.2) -> np.ndarray:
    """A top-down view centred on the ego (forward up) with every road user, ``(height, width, 3)`` uint8.

    Args:
        env: the unwrapped :class:`town_gym.env.TownDrivingEnv`, after ``reset``.
        width: image width, px.
        height: image height, px.
        resolution: scale, m per pixel.
    """
    if env.town is None or env.ego is None:
        raise RuntimeError("overview_frame() before reset(): call env.reset() first")
    cfg = replace(env.config.camera, birdview_ego_row=0.5)
    raster, _ = TownAssets(cfg).get(env.town)
    style = episode_style(replace(cfg, randomize_style=False), env.town.name, None)
    view = BirdviewRenderer(raster, cfg, style, width=width, height=height, resolution=resolution)
    ego = env.ego
    return view.render(ego.x, ego.y, ego.yaw, ego.length, ego.width, vehicle_array(env.vehicles))


def make_renderer(env: Any) -> EnvRenderer:
    """The renderer ``TownDrivingEnv.render()`` uses (built on its first call)."""
    return EnvRenderer(env.render_mode, int(env.metadata.get("render_fps", 20)))
