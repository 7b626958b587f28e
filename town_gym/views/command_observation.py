"""The route's next command added to any observation type (``EnvConfig.route_commands``).

The command and its distance come from :mod:`town_gym.routes.commands` (the vector of
:data:`~town_gym.routes.commands.COMMAND_FIELDS`); this module only joins them to the base
observation's space and values.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from town_gym.routes.commands import COMMAND_KEY, RouteCommands, command_space

if TYPE_CHECKING:  # pragma: no cover
    import gymnasium as gym

    from town_gym.views.protocol import Observation
    from town_gym.views.step_view import StepView


class CommandObservation:
    """Adds the route command to another observation type (``EnvConfig.route_commands``).

    - a ``Dict`` observation (``"dict"``) gains the key ``"command"``;
    - a flat vector (``"state"``) gains the :data:`~town_gym.routes.commands.COMMAND_FIELDS` at its
      end (28 + 5 entries);
    - any other observation (the images ``"camera"``, ``"birdview"``) becomes
      ``Dict({name: image, "command": vector})``.

    Args:
        base: the observation type it extends.
        name: the base observation's name (the image's key in the last case).
    """

    def __init__(self, base: Observation, name: str) -> None:
        import gymnasium as gym

        self.base = base
        self.name = name
        inner = base.space()
        box = command_space()
        if isinstance(inner, gym.spaces.Dict):
            if COMMAND_KEY in inner.spaces:
                raise ValueError(f"observation {name!r} already has a {COMMAND_KEY!r} key")
            self._mode = "dict"
            self._space = gym.spaces.Dict({**inner.spaces, COMMAND_KEY: box})
        elif isinstance(inner, gym.spaces.Box) and len(inner.shape) == 1:
            self._mode = "concat"
            self._space = gym.spaces.Box(np.concatenate([inner.low, box.low]).astype(inner.dtype),
                                         np.concatenate([inner.high, box.high]).astype(inner.dtype),
                                         dtype=inner.dtype)
        else:
            self._mode = "wrap"
            self._space = gym.spaces.Dict({name: inner, COMMAND_KEY: box})
        self._cache: dict[tuple[str, str, tuple], RouteCommands] = {}
        self.commands: RouteCommands | None = None

    def space(self) -> gym.Space:
        """The base space with the command added (see the class docstring)."""
        return self._space

    def reset(self, view: StepView, rng: np.random.Generator) -> None:
        """Reset the base observation and find the episode route's junctions."""
        self.base.reset(view, rng)
        route = view.route
        key = (view.town.name, route.name, route.lanes)
        commands = self._cache.get(key)
        if commands is None or commands.route is not route:
            commands = RouteCommands(view.town, route)
            if len(self._cache) < 64:  # the fixed routes; sampled routes are rarely met twice
                self._cache[key] = commands
        self.commands = commands

    def observe(self, view: StepView) -> Any:
        """The base observation with the command vector added."""
        if self.commands is None:
            raise RuntimeError("CommandObservation.observe() before reset(): call env.reset() first")
        obs = self.base.observe(view)
        vec = self.commands.vector(view.path_state.progress)
        if self._mode == "dict":
            return {**obs, COMMAND_KEY: vec}
        if self._mode == "concat":
            return np.concatenate([obs, vec.astype(obs.dtype)])
        return {self.name: obs, COMMAND_KEY: vec}
