"""What an observation type provides, and what the registry reads of the config.

An observation type reads each step through a frozen :class:`town_gym.views.step_view.StepView`
that the environment builds once per step, never the environment itself. Its factory takes the
environment's config and reads only the fields its own settings protocol names
(``StateSettings``, ``CameraSettings``: the env's ``EnvConfig`` has them all), so no view
depends on the config module above it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:  # pragma: no cover
    import gymnasium as gym
    import numpy as np

    from town_gym.views.step_view import StepView


class Observation(Protocol):
    """What an observation type provides (see the module docstring)."""

    def space(self) -> gym.Space:
        """The observation space (fixed for the env's lifetime)."""
        ...

    def reset(self, view: StepView, rng: np.random.Generator) -> None:
        """Prepare for a new episode (possibly in a new town) at its first step.

        Args:
            view: the episode's first step.
            rng: the environment's seeded generator (for per-episode draws such as the style).
        """
        ...

    def observe(self, view: StepView) -> Any:
        """The observation of the step ``view`` describes (a new object each call)."""
        ...


class ObservationSettings(Protocol):
    """What :func:`town_gym.views.observations.make_observation` reads of the config.

    The config is handed on whole to the factory, which reads its own fields.
    """

    @property
    def route_commands(self) -> bool:
        """Whether the route's next command is added to the observation."""
        ...
