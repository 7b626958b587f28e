"""Algorithm registry: names to classes with the Stable-Baselines3 shape, and their hyperparameters.

Built in: SB3's ``ppo``, ``a2c``, ``dqn``, ``sac`` and ``td3`` (``cli.td3``: SB3's TD3 with its
exploration noise as a number), and sb3-contrib's ``qrdqn`` and ``recurrent_ppo``. ``sac`` and
``td3`` need continuous actions: their YAMLs set ``env.action: continuous``.
Everything else is discovered through the entry-point group ``town_gym.algorithms``: a package
declares, in its own ``pyproject.toml``::

    [project.entry-points."town_gym.algorithms"]
    my_algo = "my_package.module:MyAlgo"

where ``MyAlgo(policy, env, seed=..., device=..., **hyperparameters)`` has SB3's ``learn``,
``predict``, ``save`` and class-method ``load``. Optional class attributes refine how the CLI
treats it: ``display_name`` (report label), ``ac_input`` (``"f_t"`` or ``"s_t"``, the
actor-critic input used to group the report's success chart) and ``report_rank`` (its place in
the report, before the builtins). ``dreamer_plugin`` registers its variants the same way, and its
classes carry all three (made from ``dreamer_plugin.variants.VARIANTS``).

Hyperparameters are data, one YAML per algorithm in ``cli/hyperparams/`` (as rl-zoo does)::

    defaults:        # protocol settings and constructor kwargs for every preset
      steps: 500000  # environment steps of the training budget
      eval_every: 10000
      val_episodes: 20
      env: {}        # keyword arguments of the training environment
      algo: {...}    # keyword arguments of the algorithm's constructor
    presets:         # named overrides, deep-merged onto defaults
      paper: {}
      debug: {...}

A family of algorithms that differ in a few values shares one file (``dreamer.yaml`` serves the
11 Dreamer variants): its ``variants`` maps each algorithm it serves to that algorithm's own
per-preset overrides, deep-merged onto the shared preset::

    variants:
      my_algo: {}                               # the shared presets as they are
      my_algo_big: {debug: {algo: {units: 64}}}
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import gymnasium as gym
import yaml

ENTRY_POINT_GROUP = "town_gym.algorithms"
HYPERPARAMS_DIR = Path(__file__).parent / "hyperparams"

#: Labels of the builtins and the follower (a plugin's label is its class's ``display_name``).
DISPLAY_NAMES: dict[str, str] = {
    "ppo": "PPO (SB3)",
    "a2c": "A2C (SB3)",
    "dqn": "DQN (SB3)",
    "sac": "SAC (SB3)",
    "td3": "TD3 (SB3)",
    "qrdqn": "QR-DQN (sb3-contrib)",
    "recurrent_ppo": "RecurrentPPO (sb3-contrib)",
    "follower": "Route follower (privileged)",
}

_BUILTINS: dict[str, str] = {
    "ppo": "stable_baselines3:PPO",
    "a2c": "stable_baselines3:A2C",
    "dqn": "stable_baselines3:DQN",
    "sac": "stable_baselines3:SAC",
    "td3": "cli.td3:TD3",
    "qrdqn": "sb3_contrib:QRDQN",
    "recurrent_ppo": "sb3_contrib:RecurrentPPO",
}

#: Name of the privileged pseudo-algorithm (evaluation only, needs no training).
FOLLOWER = "follower"


class RegistryError(LookupError):
    """An unknown or unloadable algorithm or preset; the message lists the valid choices."""


@dataclass(frozen=True)
class AlgoSpec:
    """One registered algorithm.

    Attributes:
        name: the registry name (``--algo``).
        target: ``"module:attribute"`` of the class.
        source: ``"builtin"`` or the distribution that declared the entry point.
    """

    name: str
    target: str
    source: str

    def load(self) -> type:
        """Import and return the algorithm class."""
        module, _, attr = self.target.partition(":")
        try:
            obj = importlib.import_module(module)
            for part in attr.split("."):
                obj = getattr(obj, part)
        except (ImportError, AttributeError) as e:
            raise RegistryError(f"algorithm {self.name!r} ({self.target}) cannot be loaded: {e}") from e
        return obj

    @property
    def display(self) -> str:
        """Label used in reports."""
        if self.name in DISPLAY_NAMES:
            return DISPLAY_NAMES[self.name]
        return getattr(self.load(), "display_name", self.name)

    @property
    def ac_input(self) -> str:
        """Actor-critic input for the report's grouping: ``f_t``, ``s_t`` or ``other``."""
        if self.source == "builtin":
            return "other"
        value = getattr(self.load(), "ac_input", None)
        return value if value in ("f_t", "s_t") else "other"

    @property
    def report_rank(self) -> int | None:
        """The plugin's place in the report (its class's ``report_rank``); None for the builtins."""
        if self.source == "builtin":
            return None
        rank = getattr(self.load(), "report_rank", None)
        return rank if isinstance(rank, int) else None

    @property
    def hyperparams_file(self) -> Path:
        """The YAML holding this algorithm's defaults and presets (it may not exist)."""
        return hyperparams_path(self.name) or HYPERPARAMS_DIR / f"{self.name}.yaml"


def algorithms() -> dict[str, AlgoSpec]:
    """Every registered algorithm: the builtins, then entry points of ``town_gym.algorithms``.

    An entry point that reuses a builtin name is ignored (the builtin wins) so a third-party
    package cannot silently replace a baseline.
    """
    specs = {name: AlgoSpec(name, target, "builtin") for name, target in _BUILTINS.items()}
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in specs:
            continue
        dist = ep.dist.name if ep.dist is not None else "unknown"
        specs[ep.name] = AlgoSpec(ep.name, ep.value, dist)
    return specs


def available_algorithms() -> dict[str, AlgoSpec]:
    """The registered algorithms whose class can be imported now."""
    out = {}
    for name, spec in algorithms().items():
        try:
            spec.load()
        except RegistryError:
            continue
        out[name] = spec
    return out


def get_algorithm(name: str) -> AlgoSpec:
    """The spec registered under ``name``.

    Raises:
        RegistryError: for an unknown name or a class that fails to import, listing the valid names.
    """
    avail = available_algorithms()
    if name not in avail:
        names = sorted(avail) + [FOLLOWER]
        known = algorithms()
        why = ""
        if name in known:
            try:
                known[name].load()
            except RegistryError as e:
                why = f" ({e})"
        raise RegistryError(f"unknown algorithm {name!r}{why}; valid: {', '.join(names)}")
    return avail[name]


def report_order(names: Iterable[str]) -> list[str]:
    """``names`` in the report's order.

    First the plugins by ``report_rank`` (the paper's variants in its results tables' order), then
    the builtins, the follower, and any other name alphabetically.
    """
    specs = algorithms()
    tail = (*_BUILTINS, FOLLOWER)

    def key(name: str) -> tuple[int, int, str]:
        if name in tail:
            return (1, tail.index(name), name)
        try:
            rank = specs[name].report_rank if name in specs else None
        except RegistryError:
            rank = None  # a plugin that no longer imports: listed with the unknown names
        return (0, rank, name) if rank is not None else (2, 0, name)

    return sorted(set(names), key=key)


def choose_policy(algo_cls: type, observation_space: gym.Space) -> str:
    """SB3 policy name for ``observation_space``: Cnn for images, MultiInput for dicts, else Mlp.

    Recurrent algorithms (whose aliases are ``*LstmPolicy``) get the LSTM variant of the same kind.
    """
    if isinstance(observation_space, gym.spaces.Dict):
        kind = "MultiInput"
    elif isinstance(observation_space, gym.spaces.Box) and len(observation_space.shape) == 3:
        kind = "Cnn"
    else:
        kind = "Mlp"
    aliases = set(getattr(algo_cls, "policy_aliases", {}) or {})
    for name in (f"{kind}Policy", f"{kind}LstmPolicy"):
        if name in aliases:
            return name
    return f"{kind}Policy"


# --------------------------------------------------------------------------------------------
# hyperparameters


PROTOCOL_KEYS = ("steps", "eval_every", "val_episodes", "n_envs", "torch_threads", "reward_scale")


def _deep_merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = v
    return out


_TOP_LEVEL_KEYS = ("defaults", "presets", "description", "variants")


def _read_hyperparams(path: Path) -> dict[str, Any]:
    with open(path) as f:
        data = yaml.safe_load(f) or {}
    unknown = set(data) - set(_TOP_LEVEL_KEYS)
    if unknown:
        raise RegistryError(
            f"{path}: unknown top-level keys {sorted(unknown)}; valid: {', '.join(_TOP_LEVEL_KEYS)}"
        )
    return data


def _served_by() -> dict[str, Path]:
    """Algorithm name -> the shared file whose ``variants`` serves it."""
    served: dict[str, Path] = {}
    for path in sorted(HYPERPARAMS_DIR.glob("*.yaml")):
        for name in _read_hyperparams(path).get("variants") or {}:
            if name in served or (HYPERPARAMS_DIR / f"{name}.yaml").is_file():
                raise RegistryError(f"{path}: hyperparameters of {name!r} are also given elsewhere")
            served[name] = path
    return served


def hyperparams_path(name: str) -> Path | None:
    """The YAML of algorithm ``name``: ``<name>.yaml``, or the shared file listing it in ``variants``."""
    own = HYPERPARAMS_DIR / f"{name}.yaml"
    return own if own.is_file() else _served_by().get(name)


def load_hyperparams(name: str) -> dict[str, Any]:
    """The hyperparameters of algorithm ``name`` (``{"defaults": ..., "presets": ...}``).

    From a shared file, ``presets`` holds each shared preset with ``name``'s own overrides
    deep-merged onto it.

    Raises:
        RegistryError: when the algorithm has no hyperparameter file, or its overrides name a
            preset the shared file does not have.
    """
    path = hyperparams_path(name)
    if path is None:
        own_files = [p.stem for p in HYPERPARAMS_DIR.glob("*.yaml") if "variants" not in _read_hyperparams(p)]
        have = ", ".join(sorted([*own_files, *_served_by()]))
        raise RegistryError(f"no hyperparameter file {name}.yaml for {name!r}; files exist for: {have}")
    data = _read_hyperparams(path)
    own = (data.pop("variants", None) or {}).get(name)
    if own:
        table = data.get("presets") or {}
        unknown = set(own) - set(table)
        if unknown:
            raise RegistryError(
                f"{path}: variants.{name} overrides unknown preset(s) {sorted(unknown)}; "
                f"valid: {', '.join(table)}"
            )
        data["presets"] = {p: _deep_merge(v or {}, own.get(p) or {}) for p, v in table.items()}
    return data


def presets(name: str) -> list[str]:
    """Preset names of algorithm ``name``."""
    return list((load_hyperparams(name).get("presets") or {}).keys())


def resolve_hyperparams(name: str, preset: str) -> dict[str, Any]:
    """Defaults deep-merged with ``preset`` for algorithm ``name``.

    Raises:
        RegistryError: for an unknown preset (the message lists the valid ones).
    """
    data = load_hyperparams(name)
    table = data.get("presets") or {}
    if preset not in table:
        raise RegistryError(f"unknown preset {preset!r} for {name}; valid: {', '.join(table)}")
    merged = _deep_merge(data.get("defaults") or {}, table[preset] or {})
    merged.setdefault("env", {})
    merged.setdefault("algo", {})
    return merged


def describe_input(name: str) -> str:
    """What algorithm ``name`` observes and how it acts, from its hyperparameter file (``town-gym list``).

    The observation of its defaults, then the presets that change it, and the action interface
    when it is not the 147 discrete actions: ``"camera (state: cpu, debug)"``,
    ``"camera (state: cpu, debug); continuous actions"``.

    Raises:
        RegistryError: when the algorithm has no hyperparameter file.
    """
    data = load_hyperparams(name)
    base = (data.get("defaults") or {}).get("env") or {}
    default_obs = base.get("observation", "camera")  # town_gym.config.EnvConfig's default
    by_obs: dict[str, list[str]] = {}
    actions = set()
    for preset in data.get("presets") or {}:
        env = resolve_hyperparams(name, preset)["env"]
        obs = env.get("observation", "camera")
        actions.add(env.get("action", "discrete"))
        if obs != default_obs:
            by_obs.setdefault(obs, []).append(preset)
    text = default_obs + "".join(f" ({obs}: {', '.join(p)})" for obs, p in by_obs.items())
    if actions == {"continuous"}:
        text += "; continuous actions"
    elif actions - {"discrete"}:
        text += "; actions: " + "/".join(sorted(actions))
    return text


def constructor_keys(algo_cls: type) -> list[str]:
    """Keyword arguments the algorithm's constructor accepts (beyond policy/env/seed/device)."""
    params = inspect.signature(algo_cls.__init__).parameters
    skip = {
        "self",
        "policy",
        "env",
        "seed",
        "device",
        "_init_setup_model",
        "tensorboard_log",
        "verbose",
        "config",
    }
    keys = [p for p, v in params.items() if p not in skip and v.kind not in (v.VAR_KEYWORD, v.VAR_POSITIONAL)]
    # Classes configured by a dataclass through **overrides (dreamer_plugin) accept its fields too.
    config_class = getattr(algo_cls, "config_class", None)
    if dataclasses.is_dataclass(config_class) and any(v.kind == v.VAR_KEYWORD for v in params.values()):
        keys += [f.name for f in dataclasses.fields(config_class) if f.name not in keys]
    return keys
