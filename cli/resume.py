"""Checkpoints that ``town-gym train --resume`` continues from as if the run had never stopped.

A checkpoint of step N is written at a rollout boundary (after the update that used the steps up
to N, see :class:`cli.protocol.ValidationCallback`) and holds, beside the algorithm's own file:

- ``step_<N>.zip``: the model (``model.save``): weights, optimisers, counters; SB3 also pickles
  ``_last_obs`` and ``_last_episode_starts``, the observation the next action is computed from.
- ``step_<N>.resume.npz``: the random states the next steps draw from (python, numpy, torch, the
  action space's), RecurrentPPO's LSTM state (its own checkpoint leaves it out) and, for every
  training environment, how its current episode began (the ``reset`` seed and options, or the
  env's generator state before a seedless reset) and the actions taken since. Resuming resets
  each env the same way and replays the actions: the environment is seeded only through
  ``reset`` and deterministic, so it reaches the exact state it had (and the observation SB3
  saved), without pickling the simulator. PPO, A2C and RecurrentPPO then continue bit for bit as
  if never stopped (``tests/cli/test_resume.py``). The file is data only (:func:`write_state`):
  a NumPy archive read with ``allow_pickle=False``, its structure as JSON, every array and tensor
  an entry of the archive. Runs written before it have ``step_<N>.resume.pkl``, read by a
  restricted unpickler that builds only the few data types those files hold (:func:`read_state`).
- ``step_<N>.replay.json`` (DreamerV3 agents): the manifest of the replay buffer, whose steps sit in
  append-only compressed chunk files in ``checkpoints/replay/``; only the chunks added since the
  previous checkpoint are written (see :meth:`dreamer_plugin.replay.Replay.save_chunks`).

The side files are renamed into place before ``step_<N>.zip``, so a checkpoint that exists is
complete. What a resume does not restore: a rollout that was being collected when the process
died (the resume recollects from the checkpoint), an off-policy SB3 algorithm's replay buffer
(DQN, QR-DQN restart theirs empty), the logger's files (a resumed run logs to
``logs/resume_<N>/``), and for DreamerV3 the env state and the filter's belief (a resumed Dreamer
starts fresh episodes; its replay, weights, optimisers and random states are restored).
"""

from __future__ import annotations

import copy
import importlib
import io
import json
import pickle
import random
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from cli.rundir import RunDir, RunFileError, atomic_save, checkpoint_step_of, is_temporary, read_run_file

_FIX = "delete it to resume from the checkpoint before it, or retrain with `town-gym train --overwrite`"
RESUME_SUFFIX = ".resume.npz"
#: The resume state of runs written before the data-only format (a pickle; read by _LegacyUnpickler).
LEGACY_RESUME_SUFFIX = ".resume.pkl"
REPLAY_SUFFIX = ".replay.json"
_FORMAT = 1


class EpisodeLog(gym.Wrapper):
    """Remembers how the current episode began and the actions since, so a resume can rebuild it.

    The outermost wrapper of every training environment (see :func:`cli.protocol.make_training_env`).
    """

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self._start: dict[str, Any] = {"seed": None, "options": None, "rng": None}
        self._actions: list[Any] = []

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):  # noqa: D102
        # A seedless reset draws the episode from the env's generator: remember its state.
        rng = None if seed is not None else copy.deepcopy(self.unwrapped.np_random.bit_generator.state)
        self._start = {"seed": seed, "options": copy.deepcopy(options), "rng": rng}
        self._actions = []
        return self.env.reset(seed=seed, options=options)

    def step(self, action):  # noqa: D102
        self._actions.append(copy.deepcopy(action))
        return self.env.step(action)

    def episode_snapshot(self) -> dict[str, Any]:
        """How the current episode began and the actions taken since (plain, picklable data)."""
        return {**self._start, "actions": list(self._actions)}

    def restore_episode(self, snapshot: dict[str, Any]) -> Any:
        """Rebuild the state of :meth:`episode_snapshot`'s moment; returns the current observation."""
        if snapshot["rng"] is not None:
            self.unwrapped.np_random.bit_generator.state = copy.deepcopy(snapshot["rng"])
        obs, _ = self.reset(seed=snapshot["seed"], options=snapshot["options"])
        for a in snapshot["actions"]:
            obs, _, terminated, truncated, _ = self.step(a)
            if terminated or truncated:
                raise RuntimeError(
                    "replaying the checkpoint's episode ended it early: the env is not deterministic"
                )
        return obs


def dreamer_replay(model: Any) -> Any:
    """The model's DreamerV3 replay buffer, or None for algorithms without one."""
    buf = getattr(model, "replay_buffer", None)
    if buf is None or not type(buf).__module__.startswith("dreamer_plugin"):
        return None
    return buf


def side_file(rd: RunDir, step: int, suffix: str) -> Path:
    """``checkpoints/step_<N><suffix>`` (:meth:`cli.rundir.RunDir.side_file`)."""
    return rd.side_file(step, suffix)


# --------------------------------------------------------------------------------------------
# random states


def rng_state(model: Any) -> dict[str, Any]:
    """The random states the next training steps draw from."""
    import torch

    state = {
        "python": random.getstate(),
        "numpy": np.random.get_state(),
        "torch": torch.get_rng_state(),
        "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else None,
        "action_space": None,
    }
    space_rng = getattr(getattr(model, "action_space", None), "_np_random", None)
    if space_rng is not None:
        state["action_space"] = copy.deepcopy(space_rng.bit_generator.state)
    return state


def set_rng_state(model: Any, state: dict[str, Any]) -> None:
    """Restore :func:`rng_state` (after ``load``, which reseeds everything from the run's seed)."""
    import torch

    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    torch.set_rng_state(state["torch"])
    cuda = state["cuda"]
    if cuda is not None and torch.cuda.is_available() and len(cuda) == torch.cuda.device_count():
        torch.cuda.set_rng_state_all(cuda)
    if state["action_space"] is not None:
        model.action_space.np_random.bit_generator.state = state["action_space"]


# --------------------------------------------------------------------------------------------
# writing and reading checkpoints


def save_checkpoint(rd: RunDir, step: int, model: Any) -> Path:
    """Write the checkpoint of ``step``: replay chunks and manifest, resume state, then the model.

    Returns:
        The checkpoint path (``checkpoints/step_<N>.zip``).
    """
    venv = model.get_env()
    episodes = None
    if venv is not None and all(venv.env_is_wrapped(EpisodeLog)):
        episodes = venv.env_method("episode_snapshot")
    state = {
        "format": _FORMAT,
        "step": int(step),
        "rng": rng_state(model),
        "episodes": episodes,
        # sb3-contrib's RecurrentPPO leaves its LSTM state out of its checkpoint
        "lstm": copy.deepcopy(getattr(model, "_last_lstm_states", None)),
    }
    if dreamer_replay(model) is not None:
        # the chunks go straight to checkpoints/replay/ (rd.replay_dir: replay/ beside the
        # manifest, each one atomic), the manifest beside the checkpoint; it is listed by the
        # checkpoint only once step_<N>.zip exists.
        model.save_replay(side_file(rd, step, REPLAY_SUFFIX))

    def save(tmp: Path) -> None:
        write_state(tmp.with_name(tmp.stem + RESUME_SUFFIX), state)
        model.save(tmp)

    ckpt = rd.checkpoint(step)
    atomic_save(ckpt, save)
    return ckpt


# --------------------------------------------------------------------------------------------
# the resume state as data: JSON structure and NumPy arrays, nothing that runs code when read

_TREE = "__tree__"
#: Named tuples a resume state may hold, by ``module.qualname`` (RecurrentPPO's LSTM state).
_NAMED_TUPLES = ("sb3_contrib.common.recurrent.type_aliases.RNNStates",)


def _encode(obj: Any, arrays: dict[str, np.ndarray]) -> Any:
    """``obj`` as JSON data; arrays and tensors go into ``arrays`` and are referred to by key."""
    import torch

    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, (int, float)) and not isinstance(obj, np.generic):
        return obj
    if isinstance(obj, (np.ndarray, np.generic, torch.Tensor)):
        key = f"a{len(arrays)}"
        if isinstance(obj, torch.Tensor):
            arrays[key] = obj.detach().cpu().numpy()
            return {"__tensor__": key}
        arrays[key] = np.asarray(obj)
        return {"__array__": key, "scalar": isinstance(obj, np.generic)}
    if isinstance(obj, tuple) and hasattr(obj, "_fields"):
        name = f"{type(obj).__module__}.{type(obj).__qualname__}"
        if name not in _NAMED_TUPLES:
            raise TypeError(f"resume state holds a {name}, which is not one of {_NAMED_TUPLES}")
        return {"__namedtuple__": name, "items": [_encode(x, arrays) for x in obj]}
    if isinstance(obj, tuple):
        return {"__tuple__": [_encode(x, arrays) for x in obj]}
    if isinstance(obj, list):
        return [_encode(x, arrays) for x in obj]
    if isinstance(obj, dict):
        return {"__dict__": [[_encode(k, arrays), _encode(v, arrays)] for k, v in obj.items()]}
    raise TypeError(f"resume state holds a {type(obj).__module__}.{type(obj).__qualname__}, not data")


def _decode(obj: Any, arrays: Any) -> Any:
    import torch

    if isinstance(obj, list):
        return [_decode(x, arrays) for x in obj]
    if not isinstance(obj, dict):
        return obj
    if "__tensor__" in obj:
        return torch.from_numpy(np.array(arrays[obj["__tensor__"]]))
    if "__array__" in obj:
        a = np.array(arrays[obj["__array__"]])
        return a[()] if obj.get("scalar") else a
    if "__tuple__" in obj:
        return tuple(_decode(x, arrays) for x in obj["__tuple__"])
    if "__namedtuple__" in obj:
        name = obj["__namedtuple__"]
        if name not in _NAMED_TUPLES:
            raise ValueError(f"unknown named tuple {name!r}")
        module, _, cls = name.rpartition(".")
        return getattr(importlib.import_module(module), cls)(*(_decode(x, arrays) for x in obj["items"]))
    if "__dict__" in obj:
        return {_decode(k, arrays): _decode(v, arrays) for k, v in obj["__dict__"]}
    raise ValueError(f"unknown entry {sorted(obj)} in the resume state")


def write_state(path: Path, state: dict[str, Any]) -> None:
    """Write ``state`` (plain data, arrays, tensors) as a data-only NumPy archive at ``path``."""
    arrays: dict[str, np.ndarray] = {}
    tree = json.dumps(_encode(state, arrays))
    with open(path, "wb") as f:
        np.savez(f, **{_TREE: np.array(tree)}, **arrays)


_NUMPY_CORE = ("numpy.core.multiarray", "numpy._core.multiarray")  # NumPy 1 and 2 names


class _LegacyUnpickler(pickle.Unpickler):
    """Reads the ``.resume.pkl`` files of older runs, building only the data types they hold.

    Those files hold dicts, lists, tuples, numbers and strings (the pickle's own opcodes), NumPy
    arrays, scalars and dtypes, torch tensors (the random states) and RecurrentPPO's
    ``RNNStates``. Every other global, a function that could run code above all, is refused. A
    torch tensor's storage comes as bytes that torch reads with its own unpickler: it is read here
    with ``torch.load(weights_only=True)``.
    """

    _ALLOWED = {
        ("collections", "OrderedDict"),
        ("builtins", "set"),
        ("builtins", "frozenset"),
        ("builtins", "complex"),
        ("numpy", "dtype"),
        ("numpy", "ndarray"),
        *((m, n) for m in _NUMPY_CORE for n in ("scalar", "_reconstruct")),
        *((m.replace("multiarray", "numeric"), "_frombuffer") for m in _NUMPY_CORE),
        ("torch._utils", "_rebuild_tensor_v2"),
        ("sb3_contrib.common.recurrent.type_aliases", "RNNStates"),
    }

    def find_class(self, module: str, name: str) -> Any:  # noqa: D102
        if (module, name) == ("torch.storage", "_load_from_bytes"):
            return _storage_from_bytes
        if (module, name) in self._ALLOWED or (module == "numpy.dtypes" and name.endswith("DType")):
            return super().find_class(module, name)
        raise pickle.UnpicklingError(
            f"refused {module}.{name}: a resume state holds only data (it may be a crafted file)"
        )


def _storage_from_bytes(b: bytes) -> Any:
    import torch

    return torch.load(io.BytesIO(b), weights_only=True)


def read_state(path: Path) -> dict[str, Any]:
    """A resume state written by :func:`write_state` (or, for older runs, a ``.resume.pkl``).

    Neither reader runs code from the file: the archive is read with ``allow_pickle=False``, the
    pickle by :class:`_LegacyUnpickler`.

    Raises:
        ValueError: the file is not a town-gym resume state (``pickle.UnpicklingError`` for a
            pickle holding anything but data).
    """
    path = Path(path)
    if path.name.endswith(LEGACY_RESUME_SUFFIX):
        with open(path, "rb") as f:
            state = _LegacyUnpickler(f).load()
    else:
        with np.load(path, allow_pickle=False) as arrays:
            state = _decode(json.loads(str(arrays[_TREE][()])), arrays)
    if not isinstance(state, dict) or state.get("format") != _FORMAT:
        raise ValueError(f"not a town-gym resume state of format {_FORMAT}")
    return state


def state_path(rd: RunDir, step: int) -> Path | None:
    """The resume state of checkpoint ``step`` (the data-only file, else an older run's pickle; None)."""
    for suffix in (RESUME_SUFFIX, LEGACY_RESUME_SUFFIX):
        if side_file(rd, step, suffix).is_file():
            return side_file(rd, step, suffix)
    return None


def load_checkpoint(
    rd: RunDir, step: int, cls: type, venv: Any, device: str, echo: Callable[[str], None] | None = None
) -> Any:
    """Load the checkpoint of ``step`` for training on ``venv`` with everything :func:`save_checkpoint` kept.

    Raises:
        RunFileError: the checkpoint, its resume state or its replay is unreadable.
    """
    fix = _FIX
    ckpt = rd.checkpoint(step)
    spath = state_path(rd, step)
    state = None if spath is None else read_run_file(spath, read_state, "resume state", fix)
    model = read_run_file(
        ckpt,
        lambda p: cls.load(str(p), env=venv, device=device, force_reset=state is None),
        "checkpoint",
        fix,
    )
    if state is None:
        if echo:
            echo(f"{ckpt}: no resume state (an older run): the environments and random streams start afresh")
    else:
        if state["episodes"] is not None and getattr(model, "_last_obs", None) is not None:
            if len(state["episodes"]) != venv.num_envs:
                raise RunFileError(
                    f"{spath}: holds {len(state['episodes'])} environments, the run has "
                    f"{venv.num_envs}; restore n_envs in config.yaml"
                )
            for i, snap in enumerate(state["episodes"]):
                venv.env_method("restore_episode", snap, indices=[i])
            if state.get("lstm") is not None:
                model._last_lstm_states = _to_device(state["lstm"], model.device)
        set_rng_state(model, state["rng"])
    if dreamer_replay(model) is not None:
        manifest = side_file(rd, step, REPLAY_SUFFIX)
        if manifest.is_file():
            read_run_file(manifest, model.load_replay, "replay", fix)
        elif echo:
            echo(f"{ckpt}: no replay saved with it (an older run): training continues on an empty replay")
    return model


def _to_device(obj: Any, device: Any) -> Any:
    """``obj`` (tensors in tuples and named tuples) moved to ``device``."""
    if hasattr(obj, "to"):
        return obj.to(device)
    if isinstance(obj, tuple):
        items = [_to_device(x, device) for x in obj]
        return type(obj)(*items) if hasattr(obj, "_fields") else tuple(items)
    return obj


def remove_leftovers(rd: RunDir) -> list[Path]:
    """Delete what a killed ``train`` left: temporaries, and side files of a checkpoint never completed."""
    gone = rd.remove_temporaries()
    if rd.checkpoints.is_dir():
        have = set(rd.checkpoint_steps())
        for p in rd.checkpoints.iterdir():
            step = checkpoint_step_of(p)
            if step is not None and step not in have and p.suffix != ".zip" and not is_temporary(p):
                p.unlink(missing_ok=True)
                gone.append(p)
    prune_replay(rd)
    return gone


def prune_replay(rd: RunDir) -> None:
    """Delete the replay chunks that no remaining checkpoint lists."""
    folder = rd.replay_dir
    if not folder.is_dir():
        return
    from dreamer_plugin.replay import prune_chunks

    manifests = [m for m in (side_file(rd, s, REPLAY_SUFFIX) for s in rd.checkpoint_steps()) if m.is_file()]
    for m in manifests:  # an unreadable manifest stops the pruning (its chunks may be needed) with one line
        read_run_file(m, lambda p: json.loads(p.read_text())["envs"], "replay", _FIX)
    prune_chunks(folder, manifests)
