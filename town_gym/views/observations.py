"""Pluggable observation types and their registry.

An observation type implements the protocol of ``docs/architecture.md``::

    class Observation(Protocol):
        def space(self) -> gym.Space: ...
        def reset(self, view: StepView, rng: np.random.Generator) -> None: ...  # new episode
        def observe(self, view: StepView) -> Any: ...                            # a new object

It reads the step through a frozen :class:`town_gym.views.step_view.StepView` that the environment
builds once per step, never the environment itself.

and is built by a factory ``factory(config: EnvConfig) -> Observation``. :data:`OBSERVATION_TYPES`
maps each observation name to the ``"module:attribute"`` of its factory; the module is imported
only when the observation is made, so the camera's compiled kernels load only for image
observations.

With ``EnvConfig.route_commands`` every observation type gains the route's next high-level
command and the distance to it (:class:`town_gym.routes.commands.CommandObservation`: a
``"command"`` key in dict observations, five more entries at the end of the ``state`` vector,
and ``Dict(camera=..., command=...)`` around an image).

The ``"state"`` observation (:mod:`town_gym.views.state_observation`) is **privileged**: it reads the
internal reference path, which the paper's agents never see; they use the camera.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:  # pragma: no cover
    import gymnasium as gym
    import numpy as np

    from town_gym.config import EnvConfig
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


OBSERVATION_TYPES: Mapping[str, str] = MappingProxyType({
    "state": "town_gym.views.state_observation:StateObservation",
    "camera": "town_gym.views.camera.observation:CameraObservation",
    "birdview": "town_gym.views.camera.observation:BirdviewObservation",
    "dict": "town_gym.views.camera.observation:DictObservation",
})
"""Observation name -> ``"module:factory"``. A factory takes the :class:`EnvConfig`."""


def make_observation(name: str, config: EnvConfig) -> Observation:
    """Build the observation type registered under ``name``.

    Args:
        name: a key of :data:`OBSERVATION_TYPES`.
        config: the environment's configuration.

    Returns:
        The observation object (wrapped in a ``CommandObservation`` when ``config.route_commands``).

    Raises:
        ValueError: for an unknown name (the message lists the available ones).
    """
    try:
        target = OBSERVATION_TYPES[name]
    except KeyError:
        raise ValueError(
            f"unknown observation {name!r}; available observations: {sorted(OBSERVATION_TYPES)}"
        ) from None
    module_name, attr = target.split(":")
    factory = getattr(importlib.import_module(module_name), attr)
    observation = factory(config)
    if config.route_commands:
        from town_gym.routes.commands import CommandObservation

        observation = CommandObservation(observation, name)
    return observation
