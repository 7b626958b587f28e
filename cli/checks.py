"""Checks of a run's settings before anything is written: seed, device, constructor and config types.

``town-gym train`` resolves a run's configuration (:func:`cli.protocol.make_run_config`) and runs
these checks on it, so a setting that would fail inside torch or SB3 minutes later fails at once
with one line naming it and what it should be.
"""

from __future__ import annotations

import dataclasses
import inspect
import types
import typing
from collections.abc import Callable, Mapping, Sequence
from typing import Any


def comma_list(value: str | None) -> list[str]:
    """The items of a comma-separated option (``"ppo, a2c"`` -> ``["ppo", "a2c"]``), blanks dropped."""
    return [v.strip() for v in value.split(",") if v.strip()] if value else []


#: Largest training seed: SB3 seeds numpy's legacy generator, which takes 32-bit seeds.
MAX_SEED = 2**32 - 1


class ConfigError(ValueError):
    """A bad run configuration; the message lists the valid choices."""


def check_seed(seed: Any) -> None:
    """Reject a training seed outside ``0 .. MAX_SEED`` (SB3 and the env seeds need it non-negative)."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise ConfigError(f"--seed must be an integer from 0 to {MAX_SEED}, got {seed!r}")


def check_device(device: str, name: str = "--device") -> None:
    """Reject a torch device this machine does not have ("auto" always works: CUDA when present).

    Args:
        device: the device name.
        name: where it was given, for the message (``--device``, or ``device`` of a config.yaml).

    Raises:
        ConfigError: not a device name, or a CUDA/MPS device that is not available here.
    """
    if device == "auto":
        return
    import torch

    try:
        dev = torch.device(device)
    except (RuntimeError, TypeError, ValueError) as e:
        raise ConfigError(f"{name} {device!r} is not a torch device; use auto, cpu, cuda or cuda:N") from e
    if dev.type == "cuda":
        n = torch.cuda.device_count() if torch.cuda.is_available() else 0
        if n == 0:
            raise ConfigError(f"{name} {device}: no CUDA GPU is visible here; use cpu or auto")
        if dev.index is not None and dev.index >= n:
            raise ConfigError(f"{name} {device}: only {n} CUDA GPU(s) here (cuda:0 .. cuda:{n - 1})")
    elif dev.type == "mps" and not torch.backends.mps.is_available():
        raise ConfigError(f"{name} {device}: MPS is not available here; use cpu or auto")
    elif dev.type not in ("cpu", "cuda", "mps"):
        raise ConfigError(f"{name} {device}: unsupported device type; use auto, cpu, cuda or cuda:N")


def _kwarg_hints(cls: type) -> dict[str, tuple[Any, Any]]:
    """``{keyword: (annotation, default)}`` of the constructor, with a config dataclass's fields."""
    out: dict[str, tuple[Any, Any]] = {}
    sig = inspect.signature(cls.__init__)
    try:
        hints = typing.get_type_hints(cls.__init__)
    except Exception:  # noqa: BLE001 - a forward reference of another parameter (SB3's "VecEnv")
        hints = {n: p.annotation for n, p in sig.parameters.items() if not isinstance(p.annotation, str)}
    for name, p in sig.parameters.items():
        out[name] = (hints.get(name, inspect.Parameter.empty), p.default)
    config_class = getattr(cls, "config_class", None)
    if dataclasses.is_dataclass(config_class):
        try:
            chints = typing.get_type_hints(config_class)
        except Exception:  # noqa: BLE001
            chints = {}
        for f in dataclasses.fields(config_class):
            default = f.default if f.default is not dataclasses.MISSING else inspect.Parameter.empty
            out.setdefault(f.name, (chints.get(f.name, inspect.Parameter.empty), default))
    return out


def _matches(value: Any, hint: Any) -> bool | None:
    """Whether a YAML value fits an annotation (None: the annotation is beyond this check)."""
    if hint is Any:
        return True
    if hint is None or hint is type(None):
        return value is None
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        verdicts = [_matches(value, a) for a in args]
        return True if any(v for v in verdicts) else (None if None in verdicts else False)
    if origin is typing.Literal:
        return value in args
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if hint is str:
        return isinstance(value, str)
    if origin in (list, tuple, Sequence) or hint in (list, tuple):
        return isinstance(value, (list, tuple))
    if origin in (dict, Mapping) or hint is dict:
        return isinstance(value, dict)
    if origin is type or origin is Callable or hint is Callable:
        return False  # YAML gives no classes or functions
    if isinstance(hint, type):
        return isinstance(value, hint)
    return None


def _type_name(hint: Any) -> str:
    if hint is type(None):
        return "null"
    args = typing.get_args(hint)
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in args)
    if typing.get_origin(hint) is typing.Literal:
        return " or ".join(repr(a) for a in args)
    return getattr(hint, "__name__", None) or str(hint).replace("typing.", "")


def check_algo_kwargs(cls: type, algo_kwargs: Mapping[str, Any], where: str) -> None:
    """Check every constructor keyword's type against the constructor (annotation, else default).

    Raises:
        ConfigError: ``algo.<key>=<value>`` has the wrong type, naming the expected one.
    """
    hints = _kwarg_hints(cls)
    for name, value in algo_kwargs.items():
        hint, default = hints.get(name, (inspect.Parameter.empty, inspect.Parameter.empty))
        if hint is inspect.Parameter.empty:
            if default is inspect.Parameter.empty or default is None:
                continue
            hint = type(default)
        if _matches(value, hint) is False:
            raise ConfigError(
                f"algo.{name}={value!r} ({type(value).__name__}) does not fit {cls.__name__}'s "
                f"{name}: expected {_type_name(hint)}; check {where}"
            )


def check_config_values(cls: type, values: Mapping[str, Any], prefix: str, where: str) -> None:
    """Check the types of settings of a config dataclass against its field annotations.

    A mapping given for a field that is itself a config dataclass (``env.camera``, ``env.ego``)
    is checked field by field against that class. Names that are not fields are left to the
    config's own constructor (which rejects them, listing the valid ones).

    Args:
        cls: the config dataclass (``town_gym.config.EnvConfig``).
        values: the settings, ``{field: value}``.
        prefix: how the user spells the settings (``"env"`` gives ``env.<field>`` in messages).
        where: what to check or change, for the message.

    Raises:
        ConfigError: ``<prefix>.<field>=<value>`` has the wrong type, naming the expected one.
    """
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    for name, value in values.items():
        if name not in names:
            continue
        hint = hints.get(name, Any)
        if isinstance(value, Mapping) and dataclasses.is_dataclass(hint):
            check_config_values(hint, value, f"{prefix}.{name}", where)
            continue
        if _matches(value, hint) is False:
            raise ConfigError(
                f"{prefix}.{name}={value!r} ({type(value).__name__}) does not fit {cls.__name__}.{name}: "
                f"expected {_type_name(hint)}; check {where}"
            )


#: Smallest image side SB3's NatureCNN accepts, px: its 8/4, 4/2 and 3/1 convolutions leave 1 x 1.
NATURE_CNN_MIN_PX = 36


def check_sb3_image_size(space: Any, policy: str, algo_kwargs: Mapping[str, Any]) -> None:
    """Reject images too small for SB3's NatureCNN before a run starts.

    SB3's ``CnnPolicy`` runs NatureCNN on the image, and ``MultiInputPolicy`` (a ``Dict``
    observation, such as the camera with route commands) on every image key; a smaller image
    fails inside torch with a kernel-size message that names neither the setting nor the fix.
    A ``policy_kwargs`` with a ``features_extractor_class`` of its own is left alone.

    Args:
        space: the training env's observation space.
        policy: the SB3 policy name the run uses.
        algo_kwargs: the algorithm's constructor keywords.

    Raises:
        ConfigError: an image key smaller than :data:`NATURE_CNN_MIN_PX` on a side.
    """
    from gymnasium import spaces
    from stable_baselines3.common.preprocessing import is_image_space, is_image_space_channels_first

    kwargs = algo_kwargs.get("policy_kwargs") or {}
    if not policy.startswith(("Cnn", "MultiInput")) or "features_extractor_class" in kwargs:
        return
    items = space.spaces.items() if isinstance(space, spaces.Dict) else [("image", space)]
    for key, sub in items:
        if not is_image_space(sub):
            continue
        h, w = sub.shape[1:] if is_image_space_channels_first(sub) else sub.shape[:2]
        if min(h, w) < NATURE_CNN_MIN_PX:
            prefix = "env.camera.birdview_" if key == "birdview" else "env.camera."
            raise ConfigError(
                f"the {key!r} observation is {w} x {h} px, too small for SB3's NatureCNN ({policy}), "
                f"which needs at least {NATURE_CNN_MIN_PX} x {NATURE_CNN_MIN_PX}; set "
                f"{prefix}width and {prefix}height to {NATURE_CNN_MIN_PX} or more (budget cpu_camera: 64)"
            )
