"""Human and rgb_array rendering, and RecordVideo."""

import numpy as np
import pytest

from town_gym.env import TownDrivingEnv
from town_gym.views.render import FRAME_HEIGHT, FRAME_WIDTH, EnvRenderer


def test_rgb_array_frames_show_the_scene_and_metrics():
    env = TownDrivingEnv(towns="Town05", render_mode="rgb_array")
    assert env.metadata["render_fps"] == 20
    env.reset(seed=0, options={"route": "R0"})
    first = env.render()
    assert first.shape == (FRAME_HEIGHT, FRAME_WIDTH, 3) and first.dtype == np.uint8
    assert first.std() > 10
    for _ in range(10):
        env.step(10 + 3 * 21 + 18)  # straight ahead, throttle
    later = env.render()
    assert not np.array_equal(first, later)  # the car moved and the metrics line changed
    line = env._renderer.metrics_line(env)
    assert "speed" in line and "progress" in line and "return" in line
    env.close()


def test_render_mode_is_checked():
    with pytest.raises(ValueError):
        EnvRenderer("video")


def test_record_video_writes_a_file(tmp_path):
    pytest.importorskip("moviepy")
    import gymnasium as gym
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(
        TownDrivingEnv(towns="Town05", render_mode="rgb_array"),
        str(tmp_path),
        episode_trigger=lambda k: k == 0,
        disable_logger=True,
    )
    env.reset(seed=0, options={"route": "R0"})
    for _ in range(30):
        env.step(10 + 3 * 21 + 18)
    env.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 10_000
    assert isinstance(env, gym.Wrapper)


def test_human_mode_opens_a_window(monkeypatch):
    pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    env = TownDrivingEnv(towns="Town05", render_mode="human")
    env.reset(seed=0, options={"route": "R0"})
    assert env.render() is None
    env.step(10 + 3 * 21 + 18)
    env.close()


HUMAN_NO_DISPLAY = """
import os
import warnings
import pygame
before = dict(os.environ)
from town_gym.env import TownDrivingEnv
env = TownDrivingEnv(towns="Town05", observation="state", render_mode="human")
env.reset(seed=0)
with warnings.catch_warnings(record=True) as seen:
    warnings.simplefilter("always")
    for _ in range(3):
        env.step(3 * 21 + 16)  # human mode renders every step
    env.render()
print("warnings", sum("no display" in str(w.message) for w in seen))
print("mixer", pygame.mixer.get_init())
print("display", pygame.display.get_init(), pygame.font.get_init())
print("environ changed", sorted(k for k in {*before, *os.environ} if before.get(k) != os.environ.get(k)))
env.close()
"""


def test_human_mode_without_a_display_is_quiet_but_warns_once():
    import os
    import subprocess
    import sys
    from pathlib import Path

    env = {k: v for k, v in os.environ.items()
           if k not in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER", "SDL_AUDIODRIVER")}
    env["PYTHONPATH"] = str(Path(__file__).resolve().parents[2])
    res = subprocess.run([sys.executable, "-c", HUMAN_NO_DISPLAY], env=env, capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    assert "warnings 1" in res.stdout  # once, not per frame
    assert "mixer None" in res.stdout and "display True True" in res.stdout  # no audio opened
    assert "environ changed []" in res.stdout  # the offscreen driver was chosen for the init only
    for noise in ("ALSA", "XDG_RUNTIME_DIR", "audio"):
        assert noise not in res.stderr, res.stderr
