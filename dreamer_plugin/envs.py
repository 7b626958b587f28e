"""Small pixel tasks for checking that an agent learns from images (as SB3's ``common/envs``).

:class:`PixelReach` is the slow pixel test's task (``tests/dreamer_plugin/test_pixel_learning.py``):
a task that can only be solved by looking, small enough for a CPU to learn in minutes.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

__all__ = ["PixelReach"]


class PixelReach(gym.Env):
    """Move a red block under a green one; both positions are visible only in the image.

    The image is ``size`` x ``size`` RGB (uint8). A green 2 x 2 target sits at one of ``cells``
    columns near the top, a red 2 x 2 block at one of ``cells`` columns near the bottom; each
    episode draws both columns uniformly. Actions: 0 left, 1 stay, 2 right (the block stops at
    the edges). The reward is 1 on every step that ends with the block under the target, else 0;
    an episode lasts ``horizon`` steps (truncation: no terminal state).

    No vector is observed, so a policy can only do better than chance by reading the pixels.
    With the defaults the best policy averages about 18.3 per episode (it walks to the target,
    at most 7 steps, then stays), a uniformly random one about 2.6 and the best
    constant one (stay) about 2.7 (:meth:`chance_return` computes these).
    """

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, size: int = 16, cells: int = 8, horizon: int = 20, render_mode: str | None = None):
        if size < 2 * cells:
            raise ValueError(f"size must be at least 2 * cells = {2 * cells} pixels, got {size}")
        self.size, self.cells, self.horizon = size, cells, horizon
        self.render_mode = render_mode
        self.observation_space = spaces.Box(0, 255, (size, size, 3), np.uint8)
        self.action_space = spaces.Discrete(3)
        self._pos = self._goal = self._t = 0

    def _col(self, cell: int) -> int:
        return int(round(cell * (self.size - 2) / (self.cells - 1)))

    def _obs(self) -> np.ndarray:
        img = np.zeros((self.size, self.size, 3), np.uint8)
        img[..., 2] = 40  # a dark blue background
        top, bottom = self.size // 4, self.size - self.size // 4 - 2
        g, p = self._col(self._goal), self._col(self._pos)
        img[top : top + 2, g : g + 2] = (40, 220, 40)
        img[bottom : bottom + 2, p : p + 2] = (230, 40, 40)
        return img

    def reset(self, *, seed: int | None = None, options: dict | None = None):  # noqa: D102
        super().reset(seed=seed)
        self._goal = int(self.np_random.integers(self.cells))
        self._pos = int(self.np_random.integers(self.cells))
        self._t = 0
        return self._obs(), {}

    def step(self, action):  # noqa: D102
        if not self.action_space.contains(action):
            raise ValueError(f"PixelReach takes actions 0 (left), 1 (stay), 2 (right), got {action!r}")
        self._pos = int(np.clip(self._pos + int(action) - 1, 0, self.cells - 1))
        self._t += 1
        reward = float(self._pos == self._goal)
        return self._obs(), reward, False, self._t >= self.horizon, {"on_target": self._pos == self._goal}

    def render(self):  # noqa: D102
        return self._obs()

    def chance_return(self, episodes: int = 2000, seed: int = 0) -> dict[str, float]:
        """Mean returns of a uniformly random policy, of each constant action, and of the best policy."""
        rng = np.random.default_rng(seed)
        out: dict[str, float] = {}
        for name in ("random", "left", "stay", "right", "best"):
            total = 0.0
            for _ in range(episodes):
                pos, goal = int(rng.integers(self.cells)), int(rng.integers(self.cells))
                for _ in range(self.horizon):
                    if name == "random":
                        a = int(rng.integers(3))
                    elif name == "best":
                        a = 1 + int(np.sign(goal - pos))
                    else:
                        a = ("left", "stay", "right").index(name)
                    pos = int(np.clip(pos + a - 1, 0, self.cells - 1))
                    total += pos == goal
            out[name] = total / episodes
        return out
