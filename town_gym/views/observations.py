"""Pluggable observation types and their registry.

An observation type implements :class:`town_gym.views.protocol.Observation` (``docs/architecture.md``)::

    class Observation(Protocol):
        def space(self) -> gym.Space: ...
        def reset(self, view: StepView, rng: np.random.Generator) -> None: ...  # new episode
        def observe(self, view: StepView) -> Any: ...                            # a new object

It reads the step through a frozen :class:`town_gym.views.step_view.StepView` that the environment
builds once per step, never the environment itself.

and is built by a factory ``factory(config) -> Observation`` from the env's ``EnvConfig``, of which it
reads the fields its settings protocol names. :data:`OBSERVATION_TYPES`
maps each observation name to the ``"module:attribute"`` of its factory; the module is imported
only when the observation is made, so the camera's compiled kernels load only for image
observations.

With ``EnvConfig.route_commands`` every observation type gains the route's next high-level
command and the distance to it (:class:`town_gym.views.command_observation.CommandObservation`: a
``"command"`` key in dict observations, five more entries at the end of the ``state`` vector,
and ``Dict(camera=..., command=...)`` around an image).

The ``"state"`` observation (:mod:`town_gym.views.state_observation`) is **privileged**: it reads the
internal reference path, which the paper's agents never see; they use the camera.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING

from town_gym.views.command_observation import CommandObservation

if TYPE_CHECKING:  # pragma: no cover
    from town_gym.views.protocol import Observation, ObservationSettings


OBSERVATION_TYPES: Mapping[str, str] = MappingProxyType({
    "state": "town_gym.views.state_observation:StateObservation",
    "camera": "town_gym.views.camera.observation:CameraObservation",
    "birdview": "town_gym.views.camera.observation:BirdviewObservation",
    "dict": "town_gym.views.camera.observation:DictObservation",
})
"""Observation name -> ``"module:factory"``. A factory takes the env's ``EnvConfig``."""


def make_observation(name: str, config: ObservationSettings) -> Observation:
    """Build the observation type registered under ``name``.

    Args:
        name: a key of :data:`OBSERVATION_TYPES`.
        config: the environment's configuration (an ``EnvConfig``), handed to the factory.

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
        observation = CommandObservation(observation, name)
    return observation
