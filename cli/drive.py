"""Interactive and visual commands: keyboard driving, town maps, videos of a trained checkpoint.

pygame is imported only inside :func:`keyboard_drive` (it comes with highway-env as pygame-ce).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from cli import environment
from cli.rundir import RunDir, atomic_save

#: Steering command reached by holding Left/Right for a while (positive steers left).
STEER_STEPS = (0.0, 0.1, 0.25, 0.5)


def key_action(up: bool, down: bool, left: bool, right: bool, hold_steps: int) -> int:
    """The action index for a keyboard state.

    Args:
        up: throttle key held (full throttle).
        down: brake key held (full brake; wins over throttle).
        left: steer-left key held.
        right: steer-right key held.
        hold_steps: control steps the steering key has been held; the steering command grows
            through :data:`STEER_STEPS` every 5 steps (0.25 s).

    Returns:
        The nearest of the 147 actions (``town_gym.vehicle.actions.control_to_index``).
    """
    from town_gym.vehicle.actions import control_to_index

    level = STEER_STEPS[min(len(STEER_STEPS) - 1, 1 + hold_steps // 5)] if (left or right) else 0.0
    steer = level if left and not right else -level if right and not left else 0.0
    brake = 1.0 if down else 0.0
    throttle = 0.0 if down else (1.0 if up else 0.0)
    return control_to_index(steer, throttle, brake)


def keyboard_drive(
    town: str,
    route: str,
    seed: int,
    max_steps: int | None,
    fps: int,
    echo: Callable[[str], None],
    map_name: str = "carla",
) -> dict:
    """Drive ``town``/``route`` with the keyboard in a pygame window; returns the last episode summary.

    ``town`` is Town03-06, loaded on ``map_name`` (``env.map``), or a real town's explicit name
    (``CarlaTown01``).
    """
    try:
        import pygame
    except ImportError as e:  # pragma: no cover - pygame-ce ships with highway-env
        raise RuntimeError("`town-gym drive` needs pygame: pip install pygame-ce") from e
    import gymnasium as gym

    import town_gym  # noqa: F401
    from town_gym.views.render import init_pygame_display

    env = gym.make(f"TownGym/{town}-v0", render_mode="rgb_array", map=map_name)
    obs, info = env.reset(seed=seed, options={"town": town, "route": route})
    frame = np.asarray(env.render())
    if not init_pygame_display():  # display and fonts only: no audio
        warnings.warn(
            "`town-gym drive` found no display: the window is rendered offscreen and not shown", stacklevel=2
        )
    scale = max(1, 512 // max(frame.shape[:2]))
    screen = pygame.display.set_mode((frame.shape[1] * scale, frame.shape[0] * scale + 24))
    pygame.display.set_caption(f"town-gym drive: {town} {route}")
    font = pygame.font.Font(None, 22)
    clock = pygame.time.Clock()
    hold, steps, ret, summary = 0, 0, 0.0, {}
    running = True
    while running:
        for ev in pygame.event.get():
            if ev.type == pygame.QUIT or (ev.type == pygame.KEYDOWN and ev.key == pygame.K_ESCAPE):
                running = False
            elif ev.type == pygame.KEYDOWN and ev.key == pygame.K_r:
                obs, info = env.reset(seed=seed, options={"town": town, "route": route})
                ret, hold = 0.0, 0
        keys = pygame.key.get_pressed()
        left, right = bool(keys[pygame.K_LEFT]), bool(keys[pygame.K_RIGHT])
        hold = hold + 1 if (left or right) else 0
        a = key_action(bool(keys[pygame.K_UP]), bool(keys[pygame.K_DOWN]), left, right, hold)
        obs, r, term, trunc, info = env.step(a)
        ret += float(r)
        steps += 1
        line = _metrics_line(info, ret)
        _show(pygame, screen, font, np.asarray(env.render()), line, scale)
        if term or trunc:
            _echo_episode_end(echo, info, ret)
            obs, info = env.reset(seed=seed, options={"town": town, "route": route})
            ret, hold = 0.0, 0
        if max_steps is not None and steps >= max_steps:
            running = False
        clock.tick(fps)
    env.close()
    pygame.display.quit()
    return summary


def _show(pygame, screen, font, frame: np.ndarray, line: str, scale: int) -> None:
    """Draw one rendered frame, scaled, with its metrics line under it (the drive window)."""
    surf = pygame.surfarray.make_surface(np.ascontiguousarray(frame.swapaxes(0, 1)))
    screen.fill((0, 0, 0))
    screen.blit(pygame.transform.scale(surf, (frame.shape[1] * scale, frame.shape[0] * scale)), (0, 0))
    screen.blit(font.render(line, True, (255, 255, 255)), (4, frame.shape[0] * scale + 4))
    pygame.display.flip()


def _echo_episode_end(echo: Callable[[str], None], info: dict, ret: float) -> None:
    """The one line the drive window prints when an episode ends."""
    summary = environment.episode_metrics(info)
    echo(
        f"episode end: {summary['termination']}, success {summary['success']}, "
        f"distance {summary['distance_m']:.1f} m, return {ret:.1f}"
    )


def _metrics_line(info: dict, ret: float) -> str:
    def g(*names):
        for n in names:
            if n in info:
                return float(info[n])
        return float("nan")

    return (
        f"v {g('speed_kmh'):5.1f} km/h  lat {g('lateral_distance', 'd_lat'):5.2f} m  "
        f"head {g('heading_error', 'e_head'):5.3f}  progress {g('progress'):6.1f} m  return {ret:8.1f}"
    )


def render_maps(towns: list[str], out: Path) -> list[Path]:
    """Write ``<town>.png`` maps with the six routes overlaid (``town_gym.views.map_plot.plot_town_map``).

    ``towns`` are names ``town_gym.towns.get_town`` serves (``Town03``, ``CarlaTown03``).
    """
    from town_gym.towns import get_town
    from town_gym.views.map_plot import plot_town_map

    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for t in towns:
        p = out / f"{t}.png"
        atomic_save(p, lambda tmp, t=t: plot_town_map(get_town(t), tmp))
        paths.append(p)
    return paths


class _StepCallback:
    """Calls ``on_step()`` after every step of the env it wraps (a video's progress)."""

    def __init__(self, env, on_step: Callable[[], None]) -> None:
        self.env, self._on_step = env, on_step

    def __getattr__(self, name: str):
        return getattr(self.env, name)

    def step(self, action):  # noqa: D102
        out = self.env.step(action)
        self._on_step()
        return out


def video_prefix(cfg: dict, step: int, town: str) -> str:
    """File-name prefix of a run's videos: ``ALGO_seedN_stepS_TOWN``, the follower's ``follower_TOWN``.

    The follower is not trained and acts without a seed, so neither appears in its names.
    """
    from cli.registry import FOLLOWER

    if cfg["algo"] == FOLLOWER:
        return f"{FOLLOWER}_{town}"
    return f"{cfg['algo']}_seed{cfg['seed']}_step{step}_{town}"


def record_video(
    rd: RunDir,
    town: str,
    route: str | None,
    episodes: int,
    out: Path,
    progress: Callable[[int, int, int], None] | None = None,
    gif_seconds: float = 0.0,
) -> list[Path]:
    """Record held-out episodes of the selected checkpoint with ``gymnasium.wrappers.RecordVideo``.

    ``progress(episode, episodes, frame)`` is called after every frame (``town-gym video``'s bar);
    ``gif_seconds`` > 0 also writes each episode's first seconds as a GIF (:func:`video_recorder`).
    Returns the MP4s (and GIFs) written.
    """
    from cli import protocol
    from cli.evaluation import EpisodeSpec, held_out_episodes

    environment.check_town(town)
    if route is not None:
        environment.check_route(town, route)
    if town not in environment.held_out_towns():
        specs = protocol.validation_episodes(max(episodes, 2))
        specs = [s for s in specs if s.town == town][:episodes]
    else:
        specs = held_out_episodes(town, episodes)
    if route is not None:
        specs = [EpisodeSpec(town, route, s.env_seed) for s in specs]
    return record_episodes(rd, specs, out, progress, gif_seconds)


def record_episodes(
    rd: RunDir,
    specs: list,
    out: Path,
    progress: Callable[[int, int, int], None] | None = None,
    gif_seconds: float = 0.0,
) -> list[Path]:
    """Record the selected checkpoint driving ``specs`` (``EpisodeSpec``s of one town) as MP4s (and GIFs)."""
    from cli.evaluation import load_selected_actor, run_episode

    cfg = rd.read_config()
    town = specs[0].town
    actor, step = load_selected_actor(rd, cfg)
    held_out = town in environment.held_out_towns()
    env_id = environment.HELD_OUT_ENV_ID if held_out else environment.SOURCE_ENV_ID
    env = environment.make_env(env_id, cfg["env"], render_mode="rgb_array")
    prefix = video_prefix(cfg, step, town)
    env = video_recorder(env, out, prefix, gif_seconds)
    frames = [0, 0]  # episode, frame

    def on_step() -> None:
        frames[1] += 1
        if progress is not None:
            progress(frames[0], len(specs), frames[1])

    stepped = _StepCallback(env, on_step)
    try:
        for i, s in enumerate(specs):
            frames[:] = [i, 0]
            run_episode(stepped, actor, s)
    finally:
        env.close()
    return sorted([*out.glob(f"{prefix}*.mp4"), *out.glob(f"{prefix}*.gif")])


def video_recorder(
    env, out: Path, prefix: str, gif_seconds: float = 0.0, gif_every: int = 2, gif_width: int = 480
):
    """``gymnasium.wrappers.RecordVideo`` of every episode, also writing its first seconds as a GIF.

    With ``gif_seconds`` > 0 each episode's MP4 gets a GIF of the same name beside it: every
    ``gif_every``-th frame of the first ``gif_seconds`` seconds, ``gif_width`` pixels wide.
    """
    from gymnasium.wrappers import RecordVideo

    class _Recorder(RecordVideo):
        def stop_recording(self):  # noqa: D102
            if self.recorded_frames and gif_seconds > 0:
                n = int(gif_seconds * self.frames_per_sec)
                write_gif(
                    self.recorded_frames[:n:gif_every],
                    Path(self.video_folder) / f"{self._video_name}.gif",
                    self.frames_per_sec / gif_every,
                    gif_width,
                )
            super().stop_recording()

    with warnings.catch_warnings():  # an existing video folder is expected on a second call
        warnings.filterwarnings("ignore", message=".*Overwriting existing videos.*")
        return _Recorder(
            env, str(out), episode_trigger=lambda i: True, name_prefix=prefix, disable_logger=True
        )


def write_gif(frames: list[np.ndarray], path: Path, fps: float, width: int) -> Path:
    """Write RGB ``frames`` as a looping GIF ``width`` pixels wide (one shared palette), atomically."""
    from PIL import Image

    from town_gym.atomic_write import atomic_write

    h, w = frames[0].shape[:2]
    size = (width, max(1, round(h * width / w)))
    images = [Image.fromarray(np.asarray(f)).resize(size, Image.Resampling.BILINEAR) for f in frames]
    palette = images[len(images) // 2].quantize(colors=128, method=Image.Quantize.MEDIANCUT)
    quantized = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    duration = int(round(1000 / fps))
    atomic_write(
        path,
        lambda f: quantized[0].save(
            f,
            format="GIF",
            save_all=True,
            append_images=quantized[1:],
            duration=duration,
            loop=0,
            optimize=True,
        ),
    )
    return path


def agent_drive(
    rd: RunDir, town: str, route: str, seed: int, max_steps: int | None, fps: int, echo: Callable[[str], None]
) -> dict:
    """Show a run's selected checkpoint (a zoo agent's copy too) drive ``town``/``route`` in a pygame window.

    The env has the run's settings (its map and observation); Esc quits, R restarts the episode.
    Returns the last episode's summary.
    """
    try:
        import pygame
    except ImportError as e:  # pragma: no cover - pygame-ce ships with highway-env
        raise RuntimeError("`town-gym drive` needs pygame: pip install pygame-ce") from e
    from cli.evaluation import load_selected_actor

    cfg = rd.read_config()
    actor, step = load_selected_actor(rd, cfg)
    env_id = (
        environment.HELD_OUT_ENV_ID if town in environment.held_out_towns() else environment.SOURCE_ENV_ID
    )
    env = environment.make_env(env_id, cfg["env"], render_mode="rgb_array")
    try:
        obs, info = env.reset(seed=seed, options={"town": town, "route": route})
        actor.reset(seed)
        frame = np.asarray(env.render())
        pygame.init()
        scale = max(1, 512 // max(frame.shape[:2]))
        screen = pygame.display.set_mode((frame.shape[1] * scale, frame.shape[0] * scale + 24))
        pygame.display.set_caption(f"town-gym drive: {cfg['algo']} step {step} on {town} {route}")
        font = pygame.font.Font(None, 22)
        clock = pygame.time.Clock()
        # ``fps`` counts control steps (20 = real time); a run with action_repeat shows one frame per repeat
        frame_rate = max(1.0, fps / env.unwrapped.config.action_repeat)
        steps, ret, summary, running = 0, 0.0, {}, True
        while running:
            restart = False
            for ev in pygame.event.get():
                if ev.type == pygame.QUIT or (ev.type == pygame.KEYDOWN and ev.key == pygame.K_ESCAPE):
                    running = False
                elif ev.type == pygame.KEYDOWN and ev.key == pygame.K_r:
                    restart = True
            if restart:
                obs, info = env.reset(seed=seed, options={"town": town, "route": route})
                actor.reset(seed)
                ret = 0.0
            obs, r, term, trunc, info = env.step(actor.act(obs, env))
            ret += float(r)
            steps += 1
            _show(pygame, screen, font, np.asarray(env.render()), _metrics_line(info, ret), scale)
            if term or trunc:
                _echo_episode_end(echo, info, ret)
                obs, info = env.reset(seed=seed, options={"town": town, "route": route})
                actor.reset(seed)
                ret = 0.0
            if max_steps is not None and steps >= max_steps:
                running = False
            clock.tick(frame_rate)
    finally:
        env.close()
        pygame.quit()
    return summary
