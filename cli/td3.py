"""Stable-Baselines3's TD3 with its exploration noise as a YAML number (``action_noise_std``).

SB3's ``TD3(action_noise=...)`` takes an ``ActionNoise`` object, which a hyperparameter file
cannot hold, and its default (None) leaves a deterministic policy without exploration after
``learning_starts``. This subclass builds ``NormalActionNoise(0, action_noise_std)`` per action
dimension (rl-zoo's ``noise_type: normal``; 0.1 as in the TD3 paper and rl-zoo), and is
otherwise SB3's class: save, load and ``predict`` are unchanged.
"""

from __future__ import annotations

import inspect
from typing import Any

import numpy as np
import stable_baselines3
from stable_baselines3.common.noise import NormalActionNoise


class TD3(stable_baselines3.TD3):
    """SB3's TD3 plus ``action_noise_std``: Gaussian exploration noise, a fraction of the [-1, 1] range."""

    def __init__(self, policy: Any, env: Any, action_noise_std: float = 0.1, **kwargs: Any) -> None:
        if isinstance(action_noise_std, bool) or not isinstance(action_noise_std, (int, float)) \
                or not 0.0 <= action_noise_std <= 1.0:
            raise ValueError(f"action_noise_std must be a number in [0, 1], got {action_noise_std!r}")
        if action_noise_std > 0.0 and kwargs.get("action_noise") is not None:
            raise ValueError("pass action_noise_std or action_noise, not both")
        self.action_noise_std = float(action_noise_std)
        super().__init__(policy, env, **kwargs)
        space = getattr(self, "action_space", None)  # absent in load(), which restores the saved noise
        if self.action_noise is None and self.action_noise_std > 0.0 and space is not None:
            n = int(np.prod(space.shape))
            self.action_noise = NormalActionNoise(np.zeros(n), np.full(n, self.action_noise_std))


def _signature() -> inspect.Signature:
    """SB3's signature with ``action_noise_std`` added (the CLI reads the constructor's keywords from it)."""
    base = inspect.signature(stable_baselines3.TD3.__init__)
    params = list(base.parameters.values())
    at = next(i for i, p in enumerate(params) if p.name == "action_noise")
    params.insert(at, inspect.Parameter("action_noise_std", inspect.Parameter.POSITIONAL_OR_KEYWORD,
                                        default=0.1, annotation=float))
    return base.replace(parameters=params)


TD3.__init__.__signature__ = _signature()
