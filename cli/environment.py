"""The CLI's view of ``town_gym``: town split, routes, environment construction, episode metrics.

All knowledge of the environment's names lives here, so the protocol code reads the same whatever
the environment package calls things. Held-out enforcement helpers are here too; they raise
``town_gym``'s own :class:`~town_gym.towns.HeldOutTownError` (importable from here as well).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from typing import Any

import gymnasium as gym
import numpy as np

from town_gym.towns import HELD_OUT_TOWNS, SOURCE_TOWNS, TOWN_NAMES, HeldOutTownError

SOURCE_ENV_ID = "TownGym/SourceTowns-v0"
HELD_OUT_ENV_ID = "TownGym/HeldOutTowns-v0"


def all_towns() -> tuple[str, ...]:
    """Every town name."""
    return TOWN_NAMES


def source_towns() -> tuple[str, ...]:
    """Training towns (Town05, Town06)."""
    return SOURCE_TOWNS


def held_out_towns() -> tuple[str, ...]:
    """Evaluation-only towns (Town03, Town04)."""
    return HELD_OUT_TOWNS


#: Values of ``env.map`` (``town_gym.config.MAPS``), the default first.
MAPS = ("carla", "builtin")


def real_towns() -> tuple[str, ...]:
    """CARLA's real towns by their explicit names (``CarlaTown01`` ... ``CarlaTown07``)."""
    from town_gym.towns.opendrive import CARLA_TOWN_NAMES  # names only: light to import

    return CARLA_TOWN_NAMES


def map_town(town: str, map_name: str) -> str:
    """The town that the name ``town`` loads on map ``map_name`` (``Town03`` on ``carla``: ``CarlaTown03``).

    ``town`` is one of :func:`all_towns` or :func:`real_towns` (a real town's name ignores the map).

    Raises:
        ValueError: an unknown town or map (the message lists the valid ones).
    """
    if map_name not in MAPS:
        raise ValueError(f"unknown map {map_name!r}; valid: {', '.join(MAPS)}")
    if town in real_towns():
        return town
    check_town(town, real=True)
    return f"Carla{town}" if map_name == "carla" else town


def routes(town: str) -> tuple[str, ...]:
    """Route names of ``town`` (R0 ... R5)."""
    from town_gym.routes import ROUTE_NAMES  # loads the town model (numba, highway-env): only when asked

    check_town(town, real=True)
    return ROUTE_NAMES


def check_town(town: str, real: bool = False) -> None:
    """Raise ValueError listing the valid towns when ``town`` is unknown.

    ``real``: CARLA's towns by their explicit names (:func:`real_towns`) are valid too.
    """
    valid = all_towns() + (real_towns() if real else ())
    if town not in valid:
        raise ValueError(f"unknown town {town!r}; valid: {', '.join(valid)}")


def check_route(town: str, route: str) -> None:
    """Raise ValueError listing the valid routes when ``route`` is not one of ``town``'s."""
    rts = routes(town)
    if route not in rts:
        raise ValueError(f"unknown route {route!r} for {town}; valid: {', '.join(rts)}")


def assert_source_town(town: str | None, purpose: str) -> None:
    """Raise :class:`HeldOutTownError` unless ``town`` is a source town."""
    if town not in source_towns():
        raise HeldOutTownError(
            f"{town!r} may not be used for {purpose}: only the source towns {', '.join(source_towns())} are; "
            f"held-out towns {', '.join(held_out_towns())} are for final evaluation only"
        )


def assert_source_env(env_id: str) -> None:
    """Raise :class:`HeldOutTownError` unless ``env_id`` is the source-town pool or a source town."""
    allowed = {SOURCE_ENV_ID, *(f"TownGym/{t}-v0" for t in source_towns())}
    if env_id not in allowed:
        raise HeldOutTownError(
            f"training environment {env_id!r} is not a source-town environment; use {SOURCE_ENV_ID}"
        )


def env_config_keys() -> list[str]:
    """Keyword arguments of the environment (``--set env.<key>=...``)."""
    from town_gym.config import EnvConfig

    return [f.name for f in fields(EnvConfig)]


def env_config_class() -> type:
    """The environment's config dataclass (its field annotations type-check ``--set env.<key>``)."""
    from town_gym.config import EnvConfig

    return EnvConfig


def env_default(name: str) -> Any:
    """The environment's default value of the setting ``name`` (a field of its config dataclass)."""
    from town_gym.config import EnvConfig

    return EnvConfig.__dataclass_fields__[name].default


#: Environment settings that are themselves configs, so ``--set env.<name>.<field>=v`` sets one field.
NESTED_ENV = ("camera", "ego")


def set_env_key(env_kwargs: dict[str, Any], name: str, value: Any) -> None:
    """Apply one ``env.<name>`` or ``env.<camera|ego>.<field>`` setting to ``env_kwargs`` in place.

    The field names of a nested key are checked when the environment is built (the message
    lists the valid ones).

    Raises:
        ConfigError: an unknown key (the message lists the valid ones), or a nested key under a
            setting that is not a mapping.
    """
    from cli.checks import ConfigError

    valid = env_config_keys()
    key = f"env.{name}"
    head, dot, field_name = name.partition(".")
    if head not in valid or (dot and (head not in NESTED_ENV or not field_name or "." in field_name)):
        raise ConfigError(
            f"unknown --set key {key!r}; valid env keys: {', '.join('env.' + k for k in valid)} "
            f"(and env.<{'|'.join(NESTED_ENV)}>.<field>)"
        )
    if not dot:
        env_kwargs[head] = value
        return
    sub = env_kwargs.get(head) or {}
    if not isinstance(sub, Mapping):
        raise ConfigError(f"--set {key}: env.{head} is {sub!r}, not a mapping of fields")
    env_kwargs[head] = {**sub, field_name: value}


def check_training_env_kwargs(env_kwargs: Mapping[str, Any]) -> None:
    """Reject a training configuration whose town pool holds a held-out town."""
    towns = env_kwargs.get("towns")
    if towns is None:
        return
    if not isinstance(towns, (str, list, tuple)):
        raise ValueError(f"env.towns must be a town name or a list of them, got {towns!r}")
    for t in (towns,) if isinstance(towns, str) else towns:
        assert_source_town(t, "training")


def make_env(env_id: str, env_kwargs: Mapping[str, Any], training: bool = False, **extra: Any) -> gym.Env:
    """``gym.make(env_id, **env_kwargs, **extra)`` with the run's environment settings.

    ``towns`` and ``route`` in ``env_kwargs`` narrow the *training* pool only: validation and
    evaluation environments keep their id's town pool and pick routes from their episode lists,
    so both are dropped unless ``training``.
    """
    import town_gym  # noqa: F401  (registers the ids)

    kwargs = dict(env_kwargs)
    if not training:
        kwargs.pop("towns", None)
        kwargs.pop("route", None)
    elif kwargs.get("towns") is None:
        kwargs.pop("towns", None)
    return gym.make(env_id, **kwargs, **extra)


def current_town(info: Mapping[str, Any]) -> str | None:
    """The town of the episode that just started, from its reset ``info`` (None when it names none)."""
    return str(info["town"]) if "town" in info else None


def episode_metrics(info: Mapping[str, Any]) -> dict[str, Any]:
    """The CLI's per-episode record from the environment's final episode summary.

    Reads ``info["episode_metrics"]`` (``info["episode"]`` is Gymnasium's and SB3's episode statistics).
    """
    ep = info.get("episode_metrics")
    if not isinstance(ep, Mapping) or "success" not in ep:
        raise RuntimeError(
            "the environment's final info has no town_gym episode summary (info['episode_metrics']); "
            "is this a town_gym environment?"
        )
    return {
        "success": int(bool(ep["success"])),
        "termination": str(ep["termination"]),
        "distance_m": float(ep["distance_m"]),
        "collisions": int(ep["collisions"]),
        "lane_invasions": int(ep["lane_invasions"]),
        "off_center_m": float(ep["mean_off_center_m"]),
        "heading_error_rad": float(ep["mean_heading_error"]),
        "mean_speed_kmh": float(ep["mean_speed_kmh"]),
    }


class FollowerActor:
    """The privileged route follower as an :class:`~cli.evaluation.Actor` (an upper bound)."""

    def __init__(self) -> None:
        from town_gym.vehicle.follower import RouteFollower

        self._follower = RouteFollower()

    def reset(self, seed: int | None = None) -> None:  # noqa: D102
        self._follower.reset()

    def act(self, obs: Any, env: gym.Env) -> int | np.ndarray:
        """The follower's action: its table index, or ``[steer, longitudinal]`` under continuous actions."""
        index = int(self._follower.act(env.unwrapped))
        if isinstance(env.action_space, gym.spaces.Box):
            from town_gym.vehicle.actions import index_to_control

            steer, throttle, brake = index_to_control(index)
            return np.array([steer, throttle - brake], dtype=np.float32)
        return index
