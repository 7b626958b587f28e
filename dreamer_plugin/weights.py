"""Weights-only agent files: what an agent needs to act, stored as data that runs no code when read.

A checkpoint of :meth:`DreamerV3.save` holds optimiser states, counters and random states for
training on; a *weights file* holds only the networks' tensors, in the safetensors format (a JSON
header and raw little-endian arrays: reading one never unpickles anything), with the rest of what
rebuilds the agent in the header's metadata: one entry, ``town_gym``, holding a JSON record

- ``format``: the version of this record (:data:`FORMAT`);
- ``agent``: ``{"class", "policy", "config", "observation_space", "action_space"}``: the agent
  class's name (one of this package's, looked up in a fixed table, never imported by name),
  the policy name, the learner's config (:func:`~dreamer_plugin.config.config_to_dict`) and the
  spaces (:func:`space_to_dict`);
- ``facts``: whatever the writer adds (``town-gym zoo export``: the zoo name, commit, step).

One entry, with its keys sorted, because safetensors writes several metadata entries in a
varying order: the same weights then always give the same bytes (and sha256).

``save_weights(model, path)`` writes one; :func:`load` rebuilds a ready agent from one
(``dreamer_plugin.load("agent.safetensors").predict(obs)``). The model zoo of the ``town-gym``
command (``cli/zoo``) ships its Dreamer agents in this format.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from gymnasium import spaces

#: Version of the record layout of a weights file.
FORMAT = 1
#: The safetensors metadata entry holding the record (its presence marks a town-gym weights file).
META_KEY = "town_gym"


class WeightsError(ValueError):
    """A weights file that is missing, damaged or not one of ours (one line: the file and what to do)."""


# --------------------------------------------------------------------------------------------
# spaces as JSON


def _bound(values: np.ndarray) -> Any:
    """An array of bounds as JSON: one number when all are equal, else nested lists; inf as text."""

    def num(x: float) -> Any:
        x = float(x)
        return x if math.isfinite(x) else ("inf" if x > 0 else "-inf" if x < 0 else "nan")

    flat = np.asarray(values, dtype=np.float64)
    if flat.size and np.all(flat == flat.reshape(-1)[0]):
        return num(flat.reshape(-1)[0])
    return np.vectorize(num, otypes=[object])(flat).tolist()


def _unbound(value: Any, shape: tuple[int, ...], dtype: np.dtype) -> np.ndarray:
    arr = np.asarray(value, dtype=object)
    out = np.vectorize(float, otypes=[np.float64])(arr) if arr.size else np.zeros(0)
    return np.broadcast_to(out, shape).astype(dtype)


def space_to_dict(space: spaces.Space) -> dict[str, Any]:
    """A Gymnasium space as JSON data (``Box``, ``Discrete``, ``MultiDiscrete``, ``MultiBinary``, ``Dict``).

    Raises:
        TypeError: another kind of space.
    """
    if isinstance(space, spaces.Box):
        return {
            "type": "Box",
            "shape": list(space.shape),
            "dtype": str(space.dtype),
            "low": _bound(space.low),
            "high": _bound(space.high),
        }
    if isinstance(space, spaces.Discrete):
        return {"type": "Discrete", "n": int(space.n), "start": int(space.start)}
    if isinstance(space, spaces.MultiDiscrete):
        return {"type": "MultiDiscrete", "nvec": np.asarray(space.nvec).tolist()}
    if isinstance(space, spaces.MultiBinary):
        return {"type": "MultiBinary", "n": np.asarray(space.n).tolist()}
    if isinstance(space, spaces.Dict):
        return {"type": "Dict", "spaces": {k: space_to_dict(s) for k, s in space.spaces.items()}}
    raise TypeError(f"cannot store a {type(space).__name__} space as data")


def space_from_dict(data: Mapping[str, Any]) -> spaces.Space:
    """Rebuild a space written by :func:`space_to_dict`.

    Raises:
        ValueError: an unknown space type.
    """
    kind = data.get("type")
    if kind == "Box":
        shape = tuple(int(n) for n in data["shape"])
        dtype = np.dtype(data["dtype"])
        return spaces.Box(
            _unbound(data["low"], shape, dtype), _unbound(data["high"], shape, dtype), shape, dtype
        )
    if kind == "Discrete":
        return spaces.Discrete(int(data["n"]), start=int(data.get("start", 0)))
    if kind == "MultiDiscrete":
        return spaces.MultiDiscrete(np.asarray(data["nvec"], dtype=np.int64))
    if kind == "MultiBinary":
        return spaces.MultiBinary(data["n"])
    if kind == "Dict":
        return spaces.Dict({k: space_from_dict(s) for k, s in data["spaces"].items()})
    raise ValueError(f"unknown space type {kind!r} (Box, Discrete, MultiDiscrete, MultiBinary, Dict)")


# --------------------------------------------------------------------------------------------
# files


def sha256_of(path: str | os.PathLike) -> str:
    """The hex sha256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_tensors(
    path: str | os.PathLike, tensors: Mapping[str, torch.Tensor], record: Mapping[str, Any] | None
) -> Path:
    """Write ``tensors`` (contiguous CPU copies) and the JSON ``record`` as a safetensors file, atomically.

    ``record`` None writes a plain safetensors file (no town-gym record).
    """
    from safetensors.torch import save

    from town_gym.atomic_write import atomic_write

    data = {k: v.detach().to("cpu").contiguous().clone() for k, v in tensors.items()}
    meta = None if record is None else {META_KEY: json.dumps(record, sort_keys=True)}
    blob = save(data, metadata=meta)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda f: f.write(blob))
    return path


def read_tensors(
    path: str | os.PathLike, sha256: str | None = None
) -> tuple[dict[str, torch.Tensor], dict[str, str]]:
    """The tensors and metadata of a safetensors file (data only: no code runs).

    Args:
        path: the file.
        sha256: when given, the file's bytes must hash to it.

    Raises:
        WeightsError: the file is missing, its sha256 differs, or it is not a safetensors file.
    """
    from safetensors import SafetensorError
    from safetensors.torch import load

    path = Path(path)
    try:
        blob = path.read_bytes()
    except OSError as e:
        raise WeightsError(f"{path}: cannot read the weights file ({e.strerror or e})") from e
    if sha256 is not None:
        got = hashlib.sha256(blob).hexdigest()
        if got != sha256:
            raise WeightsError(
                f"{path}: sha256 {got[:12]}... differs from the recorded {sha256[:12]}...: the file is "
                "damaged or was replaced; reinstall it (or re-export the agent)"
            )
    try:
        tensors = load(blob)
        header_len = int.from_bytes(blob[:8], "little")
        meta = json.loads(blob[8 : 8 + header_len]).get("__metadata__") or {}
    except (SafetensorError, ValueError, UnicodeDecodeError) as e:
        raise WeightsError(f"{path}: not a safetensors weights file ({str(e).splitlines()[0]})") from e
    return tensors, dict(meta)


def read_record(meta: Mapping[str, str], path: Path) -> dict[str, Any]:
    """The town-gym record of a weights file's metadata (``format``, ``agent``, ``facts``).

    Raises:
        WeightsError: the metadata is not a town-gym weights file of a known format.
    """
    try:
        record = json.loads(meta[META_KEY])
        fmt = record.get("format")
    except (KeyError, ValueError, TypeError, AttributeError):
        record, fmt = None, None
    if fmt != FORMAT:
        raise WeightsError(
            f"{path}: not a town-gym weights file of format {FORMAT} (no {META_KEY!r} record of it in "
            "the safetensors metadata); write one with dreamer_plugin.save_weights or `town-gym zoo export`"
        )
    agent = record.get("agent")
    missing = [k for k in ("class", "policy", "observation_space", "action_space") if k not in (agent or {})]
    if missing:
        raise WeightsError(f"{path}: the weights file's agent record has no {', '.join(missing)}")
    return record


def agent_metadata(meta: Mapping[str, str], path: Path) -> dict[str, Any]:
    """The ``agent`` part of a weights file's record (:func:`read_record`)."""
    return read_record(meta, path)["agent"]


# --------------------------------------------------------------------------------------------
# Dreamer agents


def _agent_classes() -> dict[str, type]:
    """This package's agent classes by name (the only classes a weights file may name)."""
    from .agent import DreamerV3
    from .variants import VARIANT_CLASSES

    return {DreamerV3.__name__: DreamerV3, **{c.__name__: c for c in VARIANT_CLASSES.values()}}


def is_dreamer_agent(agent: Mapping[str, Any]) -> bool:
    """Whether a weights file's ``agent`` record names one of this package's agent classes."""
    return agent.get("class") in _agent_classes()


def save_weights(model: Any, path: str | os.PathLike, facts: Mapping[str, Any] | None = None) -> Path:
    """Write a Dreamer agent's network weights (no optimiser, replay or counters) as a weights file.

    Args:
        model: a :class:`~dreamer_plugin.DreamerV3` (or variant) instance.
        path: the ``.safetensors`` file to write (atomically).
        facts: further JSON data for the file's record (``facts``).

    Returns:
        The path written.
    """
    from .config import config_to_dict

    name = type(model).__name__
    if name not in _agent_classes():
        raise TypeError(f"save_weights writes dreamer_plugin agents; got a {name}")
    agent = {
        "class": name,
        "policy": model.policy_name,
        "config": config_to_dict(model.cfg),
        "observation_space": space_to_dict(model.observation_space),
        "action_space": space_to_dict(model.action_space),
    }
    record = {"format": FORMAT, "agent": agent, "facts": dict(facts or {})}
    return write_tensors(path, model.policy.state_dict(), record)


def load(path: str | os.PathLike, device: torch.device | str = "auto", sha256: str | None = None) -> Any:
    """A ready-to-act Dreamer agent from a weights file (``model.predict(obs, state, episode_start)``).

    The agent is rebuilt from the file's config and spaces and its networks get the file's
    weights (every tensor, exactly); its optimisers start fresh, so it can also train on.

    Args:
        path: a weights file written by :func:`save_weights` (``town-gym zoo`` lists the shipped ones).
        device: where to put the networks ("auto": CUDA when present).
        sha256: when given, the file must hash to it (the zoo's check).

    Raises:
        WeightsError: the file is missing, damaged, not a weights file, or names an unknown class.
    """
    if str(path).startswith("zoo:"):  # the zoo is the CLI's (cli/zoo), which this package never imports
        raise WeightsError(
            f"{path}: dreamer_plugin.load reads a weights file; load a zoo agent with "
            f"cli.zoo.load({str(path)!r}), or pass its file, cli.zoo.get({str(path)!r}).weights"
        )
    path = Path(path)
    tensors, meta = read_tensors(path, sha256)
    return build_agent(path, agent_metadata(meta, path), tensors, device)


def build_agent(
    path: Path, agent: Mapping[str, Any], tensors: Mapping[str, torch.Tensor], device: Any
) -> Any:
    """The Dreamer agent a weights file's ``agent`` record describes, with ``tensors`` as its weights.

    Raises:
        WeightsError: an unknown class, a config or weights that do not fit.
    """
    from .config import config_from_dict

    classes = _agent_classes()
    cls = classes.get(agent["class"])
    if cls is None:
        raise WeightsError(
            f"{path}: agent class {agent['class']!r} is not a dreamer_plugin agent; "
            f"known: {', '.join(classes)}"
        )
    try:
        cfg = config_from_dict(agent["config"], cls.config_class)
    except (TypeError, ValueError, KeyError) as e:
        raise WeightsError(
            f"{path}: its learner config does not fit this version ({str(e).splitlines()[0]})"
        ) from e
    model = cls(agent["policy"], env=None, device=device, config=cfg, _init_setup_model=False)
    return restore_policy(model, agent, tensors, path)


def restore_policy(model: Any, agent: Mapping[str, Any], tensors: Mapping[str, Any], path: Path) -> Any:
    """Give an unbuilt SB3-shaped ``model`` the record's spaces, build it and load ``tensors``.

    Shared by the Dreamer agents here and the zoo's SB3 agents (``cli.zoo``): the model is in
    evaluation mode afterwards.

    Raises:
        WeightsError: the tensors do not fit the model the record describes.
    """
    model.observation_space = space_from_dict(agent["observation_space"])
    model.action_space = space_from_dict(agent["action_space"])
    model.n_envs = 1
    model._setup_model()
    try:
        model.policy.load_state_dict(tensors, strict=True)
    except RuntimeError as e:
        raise WeightsError(
            f"{path}: the weights do not fit the agent they describe ({str(e).splitlines()[0]})"
        ) from e
    model.policy.set_training_mode(False)
    return model
