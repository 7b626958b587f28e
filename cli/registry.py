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
the report, before the builtins).

A family of algorithms registers through one entry point that names a mapping of algorithm
names to classes (or a function returning one); each member is an algorithm of its own, and the
entry point's name is the family's (its hyperparameter file)::

    my_family = "my_package.module:ALGORITHMS"     # {"my_algo": MyAlgo, "my_algo_big": MyAlgoBig}

``dreamer_plugin`` registers its 11 variants so (``dreamer = "dreamer_plugin.variants:
VARIANT_CLASSES"``), and its classes carry all three attributes (made from
``dreamer_plugin.variants.VARIANTS``).

Hyperparameters are data, one YAML per algorithm in ``cli/hyperparams/`` (as rl-zoo does), each
merged onto ``protocol.yaml``, the paper's protocol and the run budgets every algorithm shares.
An algorithm's file holds only its deviations from the protocol::

    defaults:        # protocol settings and constructor kwargs under every budget
      reward_scale: 0.01
      env: {}        # keyword arguments of the training environment
      algo: {...}    # keyword arguments of the algorithm's constructor
    budgets:         # deviations from the protocol's budgets of the same name, or budgets of its own
      debug: {algo: {n_steps: 64}}

A run's hyperparameters are the protocol's defaults, the file's defaults, then for each budget
named (``--budget cpu,debug``, left to right) the protocol's budget and the file's of that name,
deep-merged in that order (:func:`resolve_hyperparams`).

A family's members share the family's file (``dreamer.yaml`` serves the 11 Dreamer variants),
unless one has a file of its own. Its ``when`` picks overrides by a boolean class attribute of the
member: each ``when.<attribute>`` maps budgets to overrides, deep-merged after the budget's other
layers for every member whose class has that attribute true::

    when:
      big: {debug: {algo: {units: 64}}}        # the members with MyAlgo.big = True
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import re
from collections.abc import Iterable, Mapping, Sequence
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
    """An unknown or unloadable algorithm or budget; the message lists the valid choices."""


@dataclass(frozen=True)
class AlgoSpec:
    """One registered algorithm.

    Attributes:
        name: the registry name (``--algo``).
        target: ``"module:attribute"`` of the class.
        source: ``"builtin"`` or the distribution that declared the entry point.
        family: the name of the family entry point that registered it (None: its own entry point).
    """

    name: str
    target: str
    source: str
    family: str | None = None

    def load(self) -> type:
        """Import and return the algorithm class."""
        try:
            obj = _import(self.target)
        except Exception as e:  # noqa: BLE001 - any error of a plugin's import is its own, reported here
            raise RegistryError(f"algorithm {self.name!r} ({self.target}) cannot be loaded: {e}") from e
        if not inspect.isclass(obj):
            raise RegistryError(
                f"algorithm {self.name!r} ({self.target}) is a {type(obj).__name__}, not a class (a family "
                "entry point names a mapping of algorithm names to classes, or a function returning one)"
            )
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
        """The YAML holding this algorithm's defaults and budgets (it may not exist)."""
        return hyperparams_path(self.name) or HYPERPARAMS_DIR / f"{self.name}.yaml"


def _import(target: str) -> Any:
    module, _, attr = target.partition(":")
    obj = importlib.import_module(module)
    for part in attr.split(".") if attr else ():
        obj = getattr(obj, part)
    return obj


def expand_entry_point(ep: metadata.EntryPoint) -> list[AlgoSpec]:
    """The algorithms of one entry point: one class, or the members of a family.

    A family entry point names a mapping of algorithm names to classes, or a function returning
    one; each class becomes an :class:`AlgoSpec` of that family. An entry point that cannot be
    imported, or names anything else, stays one spec whose :meth:`AlgoSpec.load` says why.
    """
    dist = ep.dist.name if getattr(ep, "dist", None) is not None else "unknown"
    single = [AlgoSpec(ep.name, ep.value, dist)]
    try:
        obj = _import(ep.value)
        if not inspect.isclass(obj) and callable(obj) and not isinstance(obj, Mapping):
            obj = obj()
    except Exception:  # noqa: BLE001 - reported by the spec's load(), where the user asks for it
        return single
    if not isinstance(obj, Mapping) or not all(inspect.isclass(c) for c in obj.values()):
        return single
    return [AlgoSpec(str(name), f"{c.__module__}:{c.__qualname__}", dist, ep.name) for name, c in obj.items()]


def algorithms() -> dict[str, AlgoSpec]:
    """Every registered algorithm: the builtins, then entry points of ``town_gym.algorithms``.

    A family entry point adds each of its members (:func:`expand_entry_point`). An entry point or
    member that reuses a builtin name is ignored (the builtin wins) so a third-party package
    cannot silently replace a baseline.
    """
    specs = {name: AlgoSpec(name, target, "builtin") for name, target in _BUILTINS.items()}
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        for spec in expand_entry_point(ep):
            if spec.name not in _BUILTINS:
                specs[spec.name] = spec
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
        else:
            broken = [f"{n} ({s.target})" for n, s in known.items() if n not in avail]
            why = f" (entry points that do not load: {', '.join(broken)})" if broken else ""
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

#: Name of the file in :data:`HYPERPARAMS_DIR` merged under every algorithm's (it is no algorithm's).
PROTOCOL_NAME = "protocol"


def _deep_merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = v
    return out


_TOP_LEVEL_KEYS = ("defaults", "budgets", "description", "when")
_PROTOCOL_KEYS = ("defaults", "budgets", "description")


def _read_hyperparams(path: Path, valid: Sequence[str] = _TOP_LEVEL_KEYS) -> dict[str, Any]:
    with open(path) as f:
        data = yaml.safe_load(f) or {}
    if not isinstance(data, Mapping):
        raise RegistryError(f"{path}: expected a mapping of {', '.join(valid)}, got {type(data).__name__}")
    unknown = set(data) - set(valid)
    if unknown:
        hint = " ('presets' is now 'budgets')" if "presets" in unknown else ""
        raise RegistryError(
            f"{path}: unknown top-level keys {sorted(unknown)}{hint}; valid: {', '.join(valid)}"
        )
    for key in ("defaults", "budgets", "when"):
        if not isinstance(data.get(key) or {}, Mapping):
            raise RegistryError(f"{path}: {key} must be a mapping, got {data[key]!r}")
    return data


def protocol_path() -> Path:
    """The protocol file, ``protocol.yaml`` in :data:`HYPERPARAMS_DIR`."""
    return HYPERPARAMS_DIR / f"{PROTOCOL_NAME}.yaml"


def _protocol() -> dict[str, Any]:
    path = protocol_path()
    if not path.is_file():
        raise RegistryError(f"{path} is missing: it holds the protocol every algorithm's file is merged onto")
    return _read_hyperparams(path, _PROTOCOL_KEYS)


def hyperparams_path(name: str, spec: AlgoSpec | None = None) -> Path | None:
    """The YAML of algorithm ``name``: ``<name>.yaml``, else its family's ``<family>.yaml``; or None.

    ``spec`` is the algorithm's registration (looked up when not given).
    """
    if name == PROTOCOL_NAME:
        return None
    own = HYPERPARAMS_DIR / f"{name}.yaml"
    if own.is_file():
        return own
    spec = spec or algorithms().get(name)
    family = HYPERPARAMS_DIR / f"{spec.family}.yaml" if spec is not None and spec.family else None
    return family if family is not None and family.is_file() else None


def _when_layers(path: Path, data: Mapping[str, Any], name: str, table: Mapping[str, Any]) -> dict[str, list]:
    """Budget -> the ``when`` overrides that apply to algorithm ``name`` (its class's attributes)."""
    when = data.get("when") or {}
    if not when:
        return {}
    cls = get_algorithm(name).load()
    out: dict[str, list] = {}
    for attr, budgets_ in when.items():
        value = getattr(cls, str(attr), None)
        if not isinstance(value, bool):
            raise RegistryError(
                f"{path}: when.{attr}: {name}'s class {cls.__name__} has no boolean attribute {attr!r}"
            )
        unknown = set(budgets_ or {}) - set(table)
        if unknown:
            raise RegistryError(
                f"{path}: when.{attr} overrides unknown budget(s) {sorted(unknown)}; "
                f"valid: {', '.join(table)}"
            )
        if value:
            for b, v in (budgets_ or {}).items():
                out.setdefault(b, []).append(v or {})
    return out


def load_hyperparams(name: str) -> dict[str, Any]:
    """The layers of algorithm ``name``'s hyperparameters, before any budget is chosen.

    Returns:
        ``{"file": path, "defaults": [protocol's, file's], "budgets": {budget: [protocol's,
        file's, the file's ``when`` overrides that apply]}}``: each value a list of the mappings
        merged in that order, for every budget the protocol or the file defines (the protocol's
        first, in its order, then the file's own).

    Raises:
        RegistryError: when the algorithm has no hyperparameter file, or the file's ``when``
            names an attribute the algorithm's class lacks or a budget no file defines.
    """
    path = hyperparams_path(name)
    if path is None:
        specs = algorithms()
        have = ", ".join(sorted(n for n, spec in specs.items() if hyperparams_path(n, spec)))
        stale = ""
        if name in specs and specs[name].source != "builtin" and specs[name].family is None:
            stale = f" (in a family? reinstall {specs[name].source}: its entry points may be stale)"
        raise RegistryError(
            f"no hyperparameter file {name}.yaml for {name!r}{stale}; files exist for: {have}"
        )
    data, proto = _read_hyperparams(path), _protocol()
    table = {b: [v or {}] for b, v in (proto.get("budgets") or {}).items()}
    for b, v in (data.get("budgets") or {}).items():
        table.setdefault(b, []).append(v or {})
    for b, layers in _when_layers(path, data, name, table).items():
        table[b].extend(layers)
    defaults = [proto.get("defaults") or {}, data.get("defaults") or {}]
    return {"file": path, "defaults": defaults, "budgets": table}


def budgets(name: str) -> list[str]:
    """Budget names of algorithm ``name``: the protocol's, then its file's own."""
    return list(load_hyperparams(name)["budgets"])


def parse_budgets(budget: str | Sequence[str]) -> list[str]:
    """Budget names from ``"cpu,short"`` or ``["cpu", "short"]`` (items may hold commas), in order.

    Raises:
        RegistryError: when no name is given.
    """
    items = [budget] if isinstance(budget, str) else list(budget)
    names = [n.strip() for item in items for n in str(item).split(",") if n.strip()]
    if not names:
        raise RegistryError(f"no budget named in {budget!r}; give one or more, e.g. 'paper' or 'cpu,debug'")
    return names


def resolve_hyperparams(name: str, budget: str | Sequence[str]) -> dict[str, Any]:
    """The hyperparameters of algorithm ``name`` under one or several budgets.

    The protocol's defaults, the algorithm's defaults, then for each budget left to right the
    protocol's budget of that name, the algorithm file's, and the file's ``when`` overrides for
    that algorithm, deep-merged in that order (``"cpu,debug"``: ``debug`` wins where both set a
    key).

    Raises:
        RegistryError: for an unknown budget (the message lists the valid ones).
    """
    data = load_hyperparams(name)
    table = data["budgets"]
    merged: dict[str, Any] = {}
    for layer in data["defaults"]:
        merged = _deep_merge(merged, layer)
    for b in parse_budgets(budget):
        if b not in table:
            raise RegistryError(f"unknown budget {b!r} for {name}; valid: {', '.join(table)}")
        for layer in table[b]:
            merged = _deep_merge(merged, layer)
    merged.setdefault("env", {})
    merged.setdefault("algo", {})
    return merged


#: The entries of town_gym's ``observation="dict"`` (``town_gym.views.camera.observation.DictObservation``).
DICT_KEYS = ("camera", "state")


def acting_observation(observation: str, algo_kwargs: Mapping[str, Any]) -> tuple[str, str]:
    """What the agent acts on, and a note when the env gives it more than that.

    A Dreamer agent on the ``dict`` observation whose world model encodes one of its entries
    (``encoder_keys``, a regex) acts on that entry alone: the semantic variants' state agents read
    ``state`` and keep the camera frame only as their OpenCLIP targets. Their card says ``state``
    (what the policy sees, and so what the zoo compares) with the note; any other run keeps the
    env's observation name and no note.
    """
    if observation != "dict" or "encoder_keys" not in algo_kwargs:
        return observation, ""
    pattern = re.compile(str(algo_kwargs["encoder_keys"]))
    read = [k for k in DICT_KEYS if pattern.fullmatch(k)]
    if len(read) != 1:
        return observation, ""
    unread = [k for k in DICT_KEYS if k not in read]
    return read[0], (
        f"the env's `dict` observation, of which the world model and the policy read `{read[0]}` "
        f"alone, `encoder_keys: {algo_kwargs['encoder_keys']}`; its `{unread[0]}` entry serves only "
        "as training targets"
    )


def describe_input(name: str) -> str:
    """What algorithm ``name`` observes and how it acts, from its hyperparameter files (``town-gym list``).

    The observation of its defaults, then the budgets that change it, and the action interface
    when it is not the 147 discrete actions: ``"camera (state: cpu, debug)"``,
    ``"camera (state: cpu, debug); continuous actions"``.

    Raises:
        RegistryError: when the algorithm has no hyperparameter file.
    """
    data = load_hyperparams(name)
    base: dict[str, Any] = {}
    for layer in data["defaults"]:
        base = _deep_merge(base, layer)
    default_obs = (base.get("env") or {}).get("observation", "camera")  # EnvConfig's default
    by_obs: dict[str, list[str]] = {}
    actions = set()
    for budget in data["budgets"]:
        env = resolve_hyperparams(name, budget)["env"]
        obs = env.get("observation", "camera")
        actions.add(env.get("action", "discrete"))
        if obs != default_obs:
            by_obs.setdefault(obs, []).append(budget)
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
