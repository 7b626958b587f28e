"""The DreamerV3 learner with the Stable-Baselines3 algorithm API.

``DreamerV3`` subclasses SB3's ``BaseAlgorithm``, so environment wrapping (Monitor, DummyVecEnv,
VecTransposeImage), callbacks (``CheckpointCallback``, ``EvalCallback``, ``CallbackList``, plain
functions), the logger (stdout, csv, tensorboard), the progress bar and
``evaluate_policy`` work as for SB3's own algorithms. ``predict`` carries the recurrent state the
way sb3-contrib's ``RecurrentPPO`` does: pass the returned ``state`` and the ``episode_start``
flags back in on the next call.

Example::

    from dreamer_plugin import DreamerV3
    torch.set_num_threads(1)   # the caller owns the process's thread count
    model = DreamerV3("MlpPolicy", "CartPole-v1", seed=0, size="debug")
    model.learn(20_000)
    action, state = model.predict(obs, state=None, episode_start=np.ones(1, bool))

Extension points for subclasses (the paper's auxiliaries):
    - ``config_class`` / ``sizes``: a :class:`DreamerConfig` subclass with extra fields and a size
      table with a variant's switches folded in (``make_config`` rejects unknown keys for them too).
    - ``build_terms()``: return the :class:`~dreamer_plugin.world_model.LossTerm` modules to attach
      to the world model; their replay fields, recorders, losses and features are wired in
      automatically, and they are rebuilt from the saved config on ``load``.
"""

from __future__ import annotations

import ctypes
import dataclasses
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import CSVOutputFormat, JSONOutputFormat, TensorBoardOutputFormat
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback
from stable_baselines3.common.utils import safe_mean
from stable_baselines3.common.utils import set_random_seed as sb3_set_random_seed
from stable_baselines3.common.vec_env import VecEnv
from torch import nn

from town_gym.atomic_write import atomic_write

from .behavior import ActorCritic
from .config import (
    DEFAULT_SIZE,
    SIZES,
    DreamerConfig,
    _check_keys,
    config_from_dict,
    config_to_dict,
    make_config,
)
from .nets import init_stream
from .replay import Replay
from .rssm import State
from .world_model import FieldSpec, LossTerm, ObsLayout, WorldModel, action_dim

__all__ = ["DreamerV3", "DreamerPolicy", "load_weights", "tune_malloc"]

#: Checkpoint format. Format 3 holds tensors and plain data only (the spaces as data); formats 1
#: and 2 (pickled gymnasium spaces; format 1 spelled ``reward_scale`` and kept ``torch_threads``,
#: see _config_from_format_1) load too, through an allowlist of their types (:func:`load_weights`).
_FORMAT = 3
_BIT_GENERATORS = ("PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64")
_POLICIES = ("CnnPolicy", "MlpPolicy", "MultiInputPolicy")


_MALLOC_TUNED = False
_M_TRIM_THRESHOLD, _M_MMAP_MAX = -1, -4  # glibc's mallopt parameter numbers (malloc.h)


def tune_malloc(trim_threshold: int = -1) -> bool:
    """Keep freed tensor memory in the process instead of handing it back to the OS (glibc only).

    Every update frees and re-allocates the same large activation buffers. By default glibc
    serves blocks above 128 KiB-32 MiB with fresh ``mmap`` calls and returns freed heap tops to
    the OS, so each update maps its memory again and touches it page by page: about 500K minor
    page faults and 0.4-0.75 s of system time per ``debug`` update on the 2-core development
    machine. ``mallopt(M_MMAP_MAX, 0)`` serves every block from the heap and
    ``M_TRIM_THRESHOLD = -1`` (glibc: never trim) keeps freed memory there, so later updates
    reuse it; a finite threshold is not enough, since an update frees more than 1 GiB at once and
    the heap top would be trimmed again. The resident memory stays at the process's peak (which
    it reaches every update anyway). Applied once per process when a :class:`DreamerV3` is built;
    a no-op elsewhere (non-Linux, musl, or ``DREAMER_TUNE_MALLOC=0`` in the environment).

    Args:
        trim_threshold: Free heap top (bytes) that glibc may keep before returning it to the OS;
            -1 never returns it.

    Returns:
        Whether the settings were applied (now or by an earlier call).
    """
    global _MALLOC_TUNED
    if _MALLOC_TUNED:
        return True
    if not sys.platform.startswith("linux") or os.environ.get("DREAMER_TUNE_MALLOC", "1") == "0":
        return False
    try:
        libc = ctypes.CDLL("libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False  # not glibc
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    _MALLOC_TUNED = bool(mallopt(_M_MMAP_MAX, 0)) and bool(mallopt(_M_TRIM_THRESHOLD, int(trim_threshold)))
    return _MALLOC_TUNED


def space_to_data(space: spaces.Space) -> dict[str, Any]:
    """A Box, Discrete or Dict space as tensors and plain data (its generator's state included)."""
    rng = space._np_random.bit_generator.state if space._np_random is not None else None
    if isinstance(space, spaces.Box):
        return {
            "type": "Box",
            "low": torch.from_numpy(np.array(space.low)),
            "high": torch.from_numpy(np.array(space.high)),
            "dtype": np.dtype(space.dtype).str,
            "rng": rng,
        }
    if isinstance(space, spaces.Discrete):
        return {"type": "Discrete", "n": int(space.n), "start": int(space.start), "rng": rng}
    if isinstance(space, spaces.Dict):
        return {"type": "Dict", "spaces": {k: space_to_data(v) for k, v in space.spaces.items()}, "rng": rng}
    raise TypeError(f"cannot save a {type(space).__name__} space: DreamerV3 takes Box, Discrete and Dict")


def space_from_data(data: dict[str, Any]) -> spaces.Space:
    """The space :func:`space_to_data` describes."""
    kind = data["type"]
    if kind == "Box":
        dtype = np.dtype(data["dtype"])
        space = spaces.Box(data["low"].numpy().astype(dtype), data["high"].numpy().astype(dtype), dtype=dtype)
    elif kind == "Discrete":
        space = spaces.Discrete(int(data["n"]), start=int(data["start"]))
    elif kind == "Dict":
        space = spaces.Dict({k: space_from_data(v) for k, v in data["spaces"].items()})
    else:
        raise ValueError(f"unknown space type {kind!r}")
    rng = data.get("rng")
    if rng is not None:
        if rng.get("bit_generator") not in _BIT_GENERATORS:
            raise ValueError(f"unknown bit generator {rng.get('bit_generator')!r}")
        bitgen = getattr(np.random, rng["bit_generator"])()
        bitgen.state = rng
        space._np_random = np.random.Generator(bitgen)
    return space


def _bit_generator_ctor(bit_generator: Any = "MT19937") -> Any:
    """NumPy's pickle helper, for NumPy's bit generators only (the original calls any class it is given)."""
    known = {n: getattr(np.random, n) for n in _BIT_GENERATORS}
    if isinstance(bit_generator, type) and bit_generator in known.values():
        return bit_generator()
    if not isinstance(bit_generator, str) or bit_generator not in known:
        raise ValueError(f"unknown bit generator {bit_generator!r}")
    return known[bit_generator]()


def _generator_ctor(bit_generator_name: Any = "MT19937", bit_generator_ctor: Any = None) -> Any:
    """NumPy's pickle helper for a Generator, without calling a constructor the file names."""
    if isinstance(bit_generator_name, np.random.BitGenerator):
        return np.random.Generator(bit_generator_name)
    return np.random.Generator(_bit_generator_ctor(bit_generator_name))


def _legacy_globals() -> list[Any]:
    """What a format 1 or 2 checkpoint holds beyond tensors: gymnasium spaces and NumPy data.

    Passed to ``torch.load(weights_only=True)`` as its allowlist; NumPy's generator helpers are
    replaced by :func:`_generator_ctor` and :func:`_bit_generator_ctor`, which take names only.
    """
    from numpy.random.bit_generator import SeedSequence

    core = [f"numpy.{m}.multiarray" for m in ("core", "_core")]
    pcls = np.random.bit_generator.__pyx_unpickle_SeedSequence  # type: ignore[attr-defined]
    return [
        spaces.Box,
        spaces.Discrete,
        spaces.Dict,
        np.ndarray,
        np.dtype,
        *(type(np.dtype(c)) for c in "?bBhHiIlLqQefdgFD"),
        *((np._core.multiarray._reconstruct, f"{m}._reconstruct") for m in core),
        *((np._core.multiarray.scalar, f"{m}.scalar") for m in core),
        *(getattr(np.random, n) for n in _BIT_GENERATORS),
        SeedSequence,
        (pcls, "numpy.random.bit_generator.__pyx_unpickle_SeedSequence"),
        (_bit_generator_ctor, "numpy.random._pickle.__bit_generator_ctor"),
        (_generator_ctor, "numpy.random._pickle.__generator_ctor"),
    ]


def load_weights(path: str | os.PathLike) -> dict[str, Any]:
    """Read a DreamerV3 checkpoint as data, running no code from the file.

    Every format loads with ``torch.load(weights_only=True)``: format 3 holds only tensors and
    plain data; formats 1 and 2 also pickled the gymnasium spaces and NumPy arrays, dtypes and
    generators, which are allowed for them by name (:func:`_legacy_globals`); any other global is
    refused (``pickle.UnpicklingError``).

    Returns:
        The checkpoint's contents (``format``, ``config``, ``policy`` state dict, optimiser states,
        ``counters``, ``rng``, and the spaces, as data in format 3).

    Raises:
        pickle.UnpicklingError: the file holds something other than data.
        ValueError: it is not a DreamerV3 checkpoint.
    """
    import pickle

    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:
        with torch.serialization.safe_globals(_legacy_globals()):
            data = torch.load(path, map_location="cpu", weights_only=True)
        if isinstance(data, dict) and data.get("format") not in (1, 2):
            raise ValueError(f"{path}: format {data.get('format')} holds pickled objects") from None
    if not isinstance(data, dict) or data.get("format") not in (1, 2, _FORMAT):
        raise ValueError(f"{path} is not a DreamerV3 checkpoint of format 1, 2 or {_FORMAT}")
    return data


def _config_from_format_1(config: dict[str, Any]) -> dict[str, Any]:
    """A format-1 checkpoint's config in today's keys.

    Format 1 named the reward head's loss weight ``reward_scale`` (now ``reward_loss_scale``) and
    kept a ``torch_threads`` field (the caller sets the thread count now).
    """
    renamed = {"reward_scale": "reward_loss_scale"}
    return {renamed.get(k, k): v for k, v in config.items() if k != "torch_threads"}


class DreamerPolicy(nn.Module):
    """World model plus actor-critic: the module SB3 knows as ``model.policy``.

    Args:
        observation_space: Observation space as the VecEnv returns it.
        action_space: Action space.
        cfg: Configuration.
        terms: Loss terms attached to the world model.
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        cfg: DreamerConfig,
        terms: Sequence[LossTerm] = (),
    ) -> None:
        super().__init__()
        self.observation_space, self.action_space = observation_space, action_space
        self.wm = WorldModel(observation_space, action_space, cfg, terms)
        self.ac = ActorCritic(self.wm.ac_feature_dim, action_space, cfg)

    def set_training_mode(self, mode: bool) -> None:
        """SB3 compatibility: switch train/eval mode."""
        self.train(mode)


class DreamerV3(BaseAlgorithm):
    """DreamerV3 (2023 recipe) with the SB3 API.

    Args:
        policy: "CnnPolicy" (image observations), "MlpPolicy" (vector observations) or
            "MultiInputPolicy" (Dict observations of images and/or vectors). All select the same
            world-model agent; the name is checked against the observation space.
        env: Gymnasium env, env id, or VecEnv (DummyVecEnv and SubprocVecEnv work).
        seed: Seed of torch, numpy, the env and the replay sampler.
        size: The learner's size, one of :data:`dreamer_plugin.config.SIZES` (default: the paper's,
            :data:`~dreamer_plugin.config.DEFAULT_SIZE`; ``"debug"`` trains on a CPU).
        device: "auto" (CUDA when available), "cpu", "cuda", ...
        verbose: 0 silent, 1 info (SB3's stdout logger).
        tensorboard_log: Folder for tensorboard logs (None = off).
        monitor_wrapper: Wrap single envs in SB3's Monitor (episode statistics).
        stats_window_size: Episodes averaged in ``rollout/ep_rew_mean``.
        config: A complete configuration to use instead of ``size`` (overrides still apply).
        _init_setup_model: Build the networks now (``load`` passes False).
        **overrides: Any :class:`~dreamer_plugin.config.DreamerConfig` field, e.g. ``deter=512``,
            ``augment=True``, ``train_ratio=256``. Unknown names raise ``TypeError`` listing the
            valid ones.

    The process's CPU thread count is the caller's to set (``torch.set_num_threads``); the agent
    leaves it as it finds it.
    """

    config_class: ClassVar[type[DreamerConfig]] = DreamerConfig
    sizes: ClassVar[dict[str, dict[str, Any]]] = SIZES
    policy_aliases: ClassVar[dict[str, type]] = {name: DreamerPolicy for name in _POLICIES}
    policy: DreamerPolicy

    def __init__(
        self,
        policy: str,
        env: GymEnv | str | None,
        seed: int | None = None,
        size: str = DEFAULT_SIZE,
        device: torch.device | str = "auto",
        verbose: int = 0,
        tensorboard_log: str | None = None,
        monitor_wrapper: bool = True,
        stats_window_size: int = 100,
        config: DreamerConfig | None = None,
        _init_setup_model: bool = True,
        **overrides: Any,
    ) -> None:
        if not isinstance(policy, str) or policy not in _POLICIES:
            raise ValueError(f"Unknown policy {policy!r}; DreamerV3 accepts one of {', '.join(_POLICIES)}")
        if config is None:
            self.cfg = make_config(size, config_class=self.config_class, sizes=self.sizes, **overrides)
        else:
            if not isinstance(config, self.config_class):
                raise TypeError(f"config must be a {self.config_class.__name__}, got {type(config).__name__}")
            _check_keys(self.config_class, overrides, "overrides")
            self.cfg = dataclasses.replace(config, **overrides)
        self.policy_name = policy
        tune_malloc()
        super().__init__(
            policy=policy,
            env=env,
            learning_rate=self.cfg.model_lr,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            support_multi_env=True,
            monitor_wrapper=monitor_wrapper,
            seed=seed,
            stats_window_size=stats_window_size,
            supported_action_spaces=(spaces.Discrete, spaces.Box),
        )
        self._check_policy_name(policy, self.observation_space if env is not None else None)
        self.replay_buffer: Replay | None = None
        self._act_state: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None = None
        # the held prefill action of each env and its age in steps (see _sample_actions)
        self._prefill_held: tuple[list[Any], np.ndarray] | None = None
        self._explore_held: tuple[list[Any], np.ndarray] | None = None
        self._pending_reward: np.ndarray | None = None
        self._updates_due = 0.0
        self._last_metrics: dict[str, float] = {}
        self._metric_sums: dict[str, Any] = {}  # since the last record, summed where they live
        self._metric_count: dict[str, int] = {}  # updates that reported each metric since then
        if _init_setup_model:
            self._setup_model()

    # ------------------------------------------------------------------ setup
    @staticmethod
    def _check_policy_name(policy: str, space: spaces.Space | None) -> None:
        if space is None:
            return
        layout = ObsLayout.from_space(space)
        if policy == "MultiInputPolicy" and not isinstance(space, spaces.Dict):
            raise ValueError(
                f"MultiInputPolicy needs a Dict observation space, got {space}; use "
                f"{'CnnPolicy' if layout.image_keys else 'MlpPolicy'}"
            )
        if policy == "CnnPolicy" and not layout.image_keys:
            raise ValueError(
                f"CnnPolicy needs uint8 image observations (H, W, C), got {space}; use MlpPolicy"
            )
        if policy == "MlpPolicy" and layout.image_keys:
            raise ValueError(f"MlpPolicy got image observations {space}; use CnnPolicy")

    def build_terms(self) -> list[LossTerm]:
        """Loss terms to attach to the world model (none for plain DreamerV3; subclasses override)."""
        return []

    def _replay_fields(self) -> dict[str, FieldSpec]:
        wm = self.policy.wm
        fields: dict[str, FieldSpec] = {}
        space = self.observation_space
        items = space.spaces.items() if isinstance(space, spaces.Dict) else [("obs", space)]
        for key, sub in items:
            dtype = "uint8" if sub.dtype == np.uint8 else "float32"
            fields[f"obs/{key}"] = FieldSpec(tuple(sub.shape), dtype)
        fields["action"] = FieldSpec((action_dim(self.action_space),), "float32")
        fields["reward"] = FieldSpec((), "float32")
        fields["is_first"] = FieldSpec((), "bool")
        fields["is_terminal"] = FieldSpec((), "bool")
        for name, spec in wm.replay_fields().items():
            if name in fields:
                raise ValueError(f"Replay field {name!r} of a loss term clashes with a built-in field")
            fields[name] = spec
        return fields

    def _setup_model(self) -> None:
        self.set_random_seed(self.seed)
        cfg = self.cfg
        # loss terms draw their initial weights from a stream of their own: for one seed the world
        # model, actor and critic start from the same weights whichever terms a variant attaches
        with init_stream(torch.initial_seed() if self.seed is None else self.seed, "loss_terms"):
            terms = self.build_terms()
        self.policy = DreamerPolicy(self.observation_space, self.action_space, cfg, terms).to(self.device)
        if cfg.compile_rssm:
            self.policy.wm.rssm.compile_loops()
        wm, ac = self.policy.wm, self.policy.ac
        self.model_opt = torch.optim.Adam(wm.parameters(), lr=cfg.model_lr, eps=cfg.model_eps)
        self.actor_opt = torch.optim.Adam(ac.actor.parameters(), lr=cfg.actor_lr, eps=cfg.actor_eps)
        self.critic_opt = torch.optim.Adam(ac.critic.parameters(), lr=cfg.critic_lr, eps=cfg.critic_eps)
        n_envs = self.n_envs if self.env is not None else 1
        self.replay_buffer = Replay(cfg.replay_capacity, n_envs, self._replay_fields(), seed=self.seed)

    def set_random_seed(self, seed: int | None = None) -> None:
        """Seed python, numpy, torch, the action space and the env (SB3 semantics)."""
        if seed is None:
            return
        sb3_set_random_seed(seed, using_cuda=self.device.type == torch.device("cuda").type)
        self.action_space.seed(seed)
        if self.env is not None:
            self.env.seed(seed)

    # ------------------------------------------------------------------ acting
    def _obs_to_batch(self, obs: np.ndarray | dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
        """The encoder's observation keys (n, ...) -> device tensors keyed "obs/<key>" with a time axis of 1.

        Keys the encoder does not consume (``DreamerConfig.encoder_keys``) are left out: acting
        never reads them, so they are not copied to the device.
        """
        items = obs.items() if isinstance(obs, dict) else [("obs", obs)]
        encoded = self.policy.wm.layout.keys
        out = {}
        for key, val in items:
            if key in encoded:
                t = torch.as_tensor(np.asarray(val), device=self.device)
                out[f"obs/{key}"] = t[:, None]
        return out

    def _initial_act_state(self, n: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        init = self.policy.wm.rssm.initial(n)
        prev = torch.zeros(n, self.policy.wm.act_dim, device=self.device)
        return init.deter.detach().clone(), init.stoch.detach().clone(), prev

    @torch.no_grad()
    def _act(
        self,
        obs: np.ndarray | dict[str, np.ndarray],
        state: tuple[torch.Tensor, ...],
        is_first: np.ndarray,
        deterministic: bool,
    ) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
        """One filtering + policy step for n envs; returns (model action vectors, new state)."""
        wm, ac = self.policy.wm, self.policy.ac
        batch = self._obs_to_batch(obs)
        embed = wm.encode(wm.images(batch), wm.vectors(batch))[:, 0]
        deter, stoch, prev_action = state
        prev = State(deter, stoch, torch.zeros_like(stoch))
        first = torch.as_tensor(np.asarray(is_first, dtype=bool), device=self.device)
        post, _ = wm.rssm.obs_step(prev, prev_action, embed, first, sample=not deterministic)
        dist = ac.actor.dist(wm.ac_feature(post))
        sample = ac.actor.mode(dist) if deterministic else ac.actor.sample(dist)
        vec = ac.actor.to_vector(sample)
        if not ac.actor.discrete:
            vec = vec.clamp(-1.0, 1.0)
        return vec, (post.deter, post.stoch.detach(), vec)

    def _to_env_action(self, vec: torch.Tensor) -> np.ndarray:
        if isinstance(self.action_space, spaces.Discrete):
            return vec.argmax(-1).cpu().numpy()
        low, high = self.action_space.low, self.action_space.high
        a = vec.cpu().numpy()
        return (low + (a + 1.0) * 0.5 * (high - low)).astype(self.action_space.dtype)

    def _from_env_action(self, actions: np.ndarray) -> np.ndarray:
        if isinstance(self.action_space, spaces.Discrete):
            return np.eye(int(self.action_space.n), dtype=np.float32)[np.asarray(actions).reshape(-1)]
        low, high = self.action_space.low, self.action_space.high
        return (2.0 * (np.asarray(actions, np.float32) - low) / (high - low) - 1.0).astype(np.float32)

    def _prepare_obs(self, observation: np.ndarray | dict[str, np.ndarray]) -> tuple[Any, bool]:
        """Add a batch axis if needed and transpose channel-last images for a channel-first space."""
        space = self.observation_space
        items = list(observation.items()) if isinstance(observation, dict) else [("obs", observation)]
        subspaces = space.spaces if isinstance(space, spaces.Dict) else {"obs": space}
        if isinstance(space, spaces.Dict) and not isinstance(observation, dict):
            raise TypeError(
                f"Expected a dict observation with keys {list(subspaces)}, got {type(observation)}"
            )
        vectorized = None
        out = {}
        for key, val in items:
            if key not in subspaces:
                raise KeyError(f"Unexpected observation key {key!r}; expected {list(subspaces)}")
            sub = subspaces[key]
            val = np.asarray(val)
            shape = tuple(sub.shape)
            if (
                len(shape) == 3
                and val.shape[-3:] != shape
                and val.shape[-3:] == (shape[1], shape[2], shape[0])
            ):
                val = np.moveaxis(val, -1, -3)  # raw channel-last frame for a VecTransposeImage'd model
            if val.shape == shape:
                val, vec = val[None], False
            elif val.shape[1:] == shape:
                vec = True
            else:
                raise ValueError(
                    f"Observation {key!r} has shape {val.shape}; expected {shape} or (n, *{shape})"
                )
            vectorized = vec if vectorized is None else vectorized
            out[key] = val
        return (out if isinstance(space, spaces.Dict) else out["obs"]), bool(vectorized)

    def predict(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
        """Act from observations, carrying the recurrent state like sb3-contrib's RecurrentPPO.

        Args:
            observation: One observation or a batch (n, ...) (dict of such for Dict spaces).
            state: The state returned by the previous call, (deter, stoch, prev_action) arrays with
                a leading env axis; None starts every env from the initial state.
            episode_start: (n,) bool, True where an episode begins (resets that env's state).
            deterministic: Take the posterior's and the actor's modes instead of sampling.

        Returns:
            Actions (n,) / (n, action_dim) (unbatched if the input was) and the next state.
        """
        self.policy.set_training_mode(False)
        obs, vectorized = self._prepare_obs(observation)
        first_val = next(iter(obs.values())) if isinstance(obs, dict) else obs
        n = first_val.shape[0]
        if state is None:
            st = self._initial_act_state(n)
            episode_start = np.ones(n, dtype=bool)
        else:
            st = tuple(torch.as_tensor(np.asarray(s), device=self.device, dtype=torch.float32) for s in state)
        if episode_start is None:
            episode_start = np.zeros(n, dtype=bool)
        vec, new = self._act(obs, st, np.asarray(episode_start, dtype=bool).reshape(n), deterministic)
        actions = self._to_env_action(vec)
        new_state = tuple(s.cpu().numpy() for s in new)
        if not vectorized:
            actions = actions[0]
        return actions, new_state

    # ------------------------------------------------------------------ training
    def _batch_to_device(self, data: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
        """One host-to-device copy per field (pinned and asynchronous on CUDA)."""
        cuda = self.device.type == "cuda"
        out = {}
        for k, v in data.items():
            t = torch.from_numpy(np.ascontiguousarray(v))
            if cuda:
                t = t.pin_memory().to(self.device, non_blocking=True)
            out[k] = t
        return out

    def _autocast(self) -> torch.autocast:
        """bf16 autocast of the update's forward passes when ``precision="bfloat16"`` (else off)."""
        bf16 = self.cfg.precision == "bfloat16"
        return torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=bf16)

    def train_step(self) -> dict[str, torch.Tensor]:
        """One gradient update of world model, actor and critic on a replay batch; returns metrics."""
        cfg = self.cfg
        wm, ac = self.policy.wm, self.policy.ac
        self.policy.set_training_mode(True)
        batch = self._batch_to_device(self.replay_buffer.sample(cfg.batch_size, cfg.batch_length))
        progress = float(np.clip(1.0 - self._current_progress_remaining, 0.0, 1.0))
        with self._autocast():
            loss, post, metrics = wm.loss(batch, progress)
        self.model_opt.zero_grad(set_to_none=True)
        loss.backward()
        metrics["grad_norm_model"] = nn.utils.clip_grad_norm_(wm.parameters(), cfg.model_clip)
        self.model_opt.step()
        B, T = batch["is_first"].shape
        start = post.detach().map(lambda x: x.reshape(B * T, *x.shape[2:]))
        with self._autocast():
            actor_loss, critic_loss, ac_metrics = ac.loss(wm, start, batch["is_terminal"].reshape(B * T))
        metrics.update(ac_metrics)
        actor_params = list(ac.actor.parameters())
        critic_params = list(ac.critic.parameters())
        self.actor_opt.zero_grad(set_to_none=True)
        actor_loss.backward(inputs=actor_params)
        metrics["grad_norm_actor"] = nn.utils.clip_grad_norm_(actor_params, cfg.actor_clip)
        self.actor_opt.step()
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward(inputs=critic_params)
        metrics["grad_norm_critic"] = nn.utils.clip_grad_norm_(critic_params, cfg.critic_clip)
        self.critic_opt.step()
        ac.update_slow()
        self._n_updates += 1
        return metrics

    def _accumulate_metrics(self, metrics: dict[str, Any]) -> None:
        """Add one update's metrics to the sums of the current log window (no device sync)."""
        for k, v in metrics.items():
            v = v.detach().float() if torch.is_tensor(v) else float(v)
            self._metric_sums[k] = self._metric_sums[k] + v if k in self._metric_sums else v
            self._metric_count[k] = self._metric_count.get(k, 0) + 1

    def _record_metrics(self) -> None:
        """Record the mean of every metric over the updates since the last record.

        DreamerV3 and its ports report means over the log window too: one update's batch alone is
        too noisy to read a trend from.
        """
        vals = {k: float(v) / self._metric_count[k] for k, v in self._metric_sums.items()}
        self._metric_sums, self._metric_count = {}, {}
        self._last_metrics = vals
        for k, v in vals.items():
            self.logger.record(f"train/{k}", v)
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")

    def _record_infos(self, obs: Any, infos: Sequence[dict[str, Any]]) -> dict[str, np.ndarray]:
        """Extra replay fields from the loss terms for one vectorised step."""
        out: dict[str, np.ndarray] = {}
        if not self.policy.wm.terms:
            return out
        obs_dict = obs if isinstance(obs, dict) else {"obs": obs}
        for term in self.policy.wm.terms.values():
            out.update(term.record(obs_dict, infos))
        return out

    @staticmethod
    def _select(obs: Any, idx: np.ndarray) -> Any:
        return {k: v[idx] for k, v in obs.items()} if isinstance(obs, dict) else obs[idx]

    def _store(
        self,
        obs: Any,
        action: np.ndarray,
        reward: np.ndarray,
        is_first: np.ndarray,
        is_terminal: np.ndarray,
        infos: Sequence[dict[str, Any]],
        envs: np.ndarray | None = None,
    ) -> None:
        items = obs.items() if isinstance(obs, dict) else [("obs", obs)]
        step = {f"obs/{k}": np.asarray(v) for k, v in items}
        step.update(
            action=action,
            reward=np.asarray(reward, np.float32),
            is_first=np.asarray(is_first, bool),
            is_terminal=np.asarray(is_terminal, bool),
        )
        step.update(self._record_infos(obs, infos))
        self.replay_buffer.add(step, envs)

    def learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "DreamerV3",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> DreamerV3:
        """Collect experience and train.

        Each iteration runs SB3's phases in order: :meth:`_collect_step` acts once in every env
        (random actions during ``prefill``) and stores the steps, then :meth:`_train_due` runs as
        many updates as ``train_ratio`` asks (replayed steps per env step).

        Args:
            total_timesteps: Environment steps to collect (summed over envs).
            callback: SB3 callback(s), a list of them, or a function ``f(locals, globals) -> bool``.
            log_interval: Dump logs every this many finished episodes.
            tb_log_name: Name of the tensorboard run.
            reset_num_timesteps: Start the step counter (and the env) afresh.
            progress_bar: Show SB3's tqdm/rich progress bar.

        Returns:
            self
        """
        if self.env is None:
            raise ValueError("This model has no env; pass env= to DreamerV3.load(...) or call set_env(env)")
        total_timesteps, callback = self._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        self._write_run_config()
        env: VecEnv = self.env
        n = env.num_envs
        if self.replay_buffer.n_envs != n:
            raise ValueError(
                f"The replay was built for {self.replay_buffer.n_envs} env(s) but the env has {n}"
            )
        if reset_num_timesteps or self._act_state is None or self._pending_reward is None:
            self._act_state = self._initial_act_state(n)
            self._pending_reward = np.zeros(n, np.float32)
            self._last_episode_starts = np.ones(n, dtype=bool)
        callback.on_training_start(locals(), globals())
        # SB3's VecEnv wrappers (VecTransposeImage for every channel-last image env) keep a
        # reset_infos list of their own that is never filled; the innermost VecEnv's is the real one.
        base = env.unwrapped
        last_infos: list[dict[str, Any]] | None = list(getattr(base, "reset_infos", [{} for _ in range(n)]))
        while self.num_timesteps < total_timesteps:
            last_infos = self._collect_step(callback, base, last_infos, log_interval)
            if last_infos is None:
                break  # a callback asked to stop
            self._train_due(n)
        callback.on_training_end()
        return self

    def _collect_step(
        self,
        callback: BaseCallback,
        base: VecEnv,
        last_infos: list[dict[str, Any]],
        log_interval: int,
    ) -> list[dict[str, Any]] | None:
        """Act once in every env, store the steps and count finished episodes.

        Each env's current observation is stored with the reward that led to it (the replay's
        step layout: obs_t, a_t, r_t with r_t received on arriving at obs_t); an episode's final
        observation is stored at once as a step of its own (:meth:`_store_final_steps`).

        Args:
            callback: The learn call's callback.
            base: The innermost VecEnv (its ``reset_infos`` hold the infos of fresh episodes).
            last_infos: The infos returned with the current observations.
            log_interval: Dump logs every this many finished episodes.

        Returns:
            The infos of the new observations, or None when a callback stopped training.
        """
        env: VecEnv = self.env
        n = env.num_envs
        callback.on_rollout_start()
        obs = self._last_obs
        is_first = self._last_episode_starts.copy()
        actions, vec = self._sample_actions(obs, is_first)
        infos_now = [
            base.reset_infos[i] if is_first[i] and hasattr(base, "reset_infos") else last_infos[i]
            for i in range(n)
        ]
        self._store(obs, vec, self._pending_reward, is_first, np.zeros(n, bool), infos_now)
        new_obs, rewards, dones, infos = env.step(actions)
        self.num_timesteps += n
        self._update_info_buffer(infos, dones)
        callback.update_locals(locals())
        if not callback.on_step():
            callback.on_rollout_end()
            return None
        done_idx = np.flatnonzero(dones)
        self._store_final_steps(new_obs, rewards, infos, done_idx, vec.shape[1])
        self._pending_reward = np.where(dones, 0.0, rewards).astype(np.float32)
        self._last_obs = new_obs
        self._last_episode_starts = dones.astype(bool)
        self._update_current_progress_remaining(self.num_timesteps, self._total_timesteps)
        for _ in range(done_idx.size):
            self._episode_num += 1
            if log_interval and self._episode_num % log_interval == 0:
                self.dump_logs()
        callback.on_rollout_end()
        return list(infos)

    def _sample_actions(self, obs: Any, is_first: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The env actions for ``obs`` and their model vectors (one-hot or in [-1, 1]).

        During ``prefill`` the actions are uniform random, each held for ``prefill_hold`` env
        steps (a fresh one at every episode start); the filter still steps, so acting after
        prefill starts from real beliefs. Afterwards the actor samples from the posterior feature.
        """
        if self.num_timesteps < self.cfg.prefill:
            self._prefill_held = self._draw_held(self._prefill_held, is_first, self.cfg.prefill_hold, 1.0)
            actions = np.array(self._prefill_held[0])
            vec = self._from_env_action(actions)
            _, self._act_state = self._act(obs, self._act_state, is_first, False)
            self._act_state = (*self._act_state[:2], torch.as_tensor(vec, device=self.device))
            return actions, vec
        self.policy.set_training_mode(False)
        vec_t, self._act_state = self._act(obs, self._act_state, is_first, False)
        actions, vec = self._to_env_action(vec_t), vec_t.cpu().numpy().astype(np.float32)
        if self.cfg.explore_prob > 0:
            actions, vec = self._explore(actions, vec, is_first)
        return actions, vec

    def _draw_held(
        self, held: tuple[list[Any], np.ndarray] | None, is_first: np.ndarray, hold: int, prob: float
    ) -> tuple[list[Any], np.ndarray]:
        """Advance per-env held uniform random actions by one step: ``(picked, age)``.

        A held action ends after ``hold`` steps or at an episode start; an env without one then
        draws one with probability ``prob`` (``None``: none runs). ``prob`` 1 (the prefill) draws
        without consuming a coin from the action space's RNG, so its action stream is the one
        every prefill has drawn.
        """
        n = len(is_first)
        if held is None or len(held[0]) != n:
            held = ([None] * n, np.zeros(n, np.int64))
        picked, age = held
        rng = self.action_space.np_random
        for i in range(n):
            if is_first[i] or age[i] >= hold:
                picked[i] = None
            if picked[i] is None and (prob >= 1.0 or rng.random() < prob):
                picked[i], age[i] = self.action_space.sample(), 0
            if picked[i] is not None:
                age[i] += 1
        return held

    def _explore(
        self, actions: np.ndarray, vec: np.ndarray, is_first: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Replace the actor's actions by held uniform random ones where an exploration runs.

        Each env not exploring starts with probability ``explore_prob`` a uniform random action,
        held for ``explore_hold`` steps (an episode start ends it). The draws use the action
        space's RNG, which checkpoints keep. The filter state gets the action actually taken.
        """
        self._explore_held = self._draw_held(
            self._explore_held, is_first, self.cfg.explore_hold, self.cfg.explore_prob
        )
        picked = self._explore_held[0]
        if all(p is None for p in picked):
            return actions, vec
        actions = np.array([p if p is not None else a for p, a in zip(picked, actions, strict=True)])
        vec = self._from_env_action(actions)
        self._act_state = (*self._act_state[:2], torch.as_tensor(vec, device=self.device))
        return actions, vec

    def _store_final_steps(
        self,
        new_obs: Any,
        rewards: np.ndarray,
        infos: Sequence[dict[str, Any]],
        done_idx: np.ndarray,
        action_dim: int,
    ) -> None:
        """Store the final observation of each episode that just ended, as a step of its own.

        VecEnvs reset an env as soon as its episode ends, so the final observation is in
        ``infos[i]["terminal_observation"]``. It is stored with its reward and a zero action, and
        marked terminal unless the episode was truncated.
        """
        if not done_idx.size:
            return
        term_obs = [infos[i]["terminal_observation"] for i in done_idx]
        if isinstance(new_obs, dict):
            t_obs = {k: np.stack([o[k] for o in term_obs]) for k in new_obs}
        else:
            t_obs = np.stack(term_obs)
        truncated = np.array([infos[i].get("TimeLimit.truncated", False) for i in done_idx])
        self._store(
            t_obs,
            np.zeros((done_idx.size, action_dim), np.float32),
            rewards[done_idx],
            np.zeros(done_idx.size, bool),
            ~truncated,
            [infos[i] for i in done_idx],
            done_idx,
        )

    def _train_due(self, n_steps: int) -> None:
        """Run the gradient updates that ``n_steps`` new env steps owe (``train_ratio``), after prefill.

        The fractional remainder carries over to the next call (``_updates_due``, which
        checkpoints save).
        """
        cfg = self.cfg
        if self.num_timesteps < cfg.prefill or not self.replay_buffer.can_sample(cfg.batch_length):
            return
        self._updates_due += n_steps * (cfg.train_ratio / (cfg.batch_size * cfg.batch_length))
        while self._updates_due >= 1.0:
            self._updates_due -= 1.0
            self._accumulate_metrics(self.train_step())
            if self._n_updates % cfg.log_every == 0 or self._n_updates == 1:
                self._record_metrics()

    def _write_run_config(self) -> None:
        """Write the resolved config into the logger's folder (when it has one) as config.json."""
        files = (CSVOutputFormat, JSONOutputFormat, TensorBoardOutputFormat)
        folder = self.logger.get_dir()
        if not folder or not any(isinstance(f, files) for f in self.logger.output_formats):
            return  # stdout-only logging: no run folder to write into
        data = {"algo": type(self).__name__, "policy": self.policy_name, **config_to_dict(self.cfg)}
        atomic_write(Path(folder) / "config.json", lambda f: f.write(json.dumps(data, indent=2).encode()))

    def dump_logs(self) -> None:
        """Write episode statistics, timing and the latest training metrics to the logger."""
        elapsed = max((time.time_ns() - self.start_time) / 1e9, sys.float_info.epsilon)
        fps = int((self.num_timesteps - self._num_timesteps_at_start) / elapsed)
        self.logger.record("time/episodes", self._episode_num, exclude="tensorboard")
        if self.ep_info_buffer and len(self.ep_info_buffer[0]) > 0:
            self.logger.record("rollout/ep_rew_mean", safe_mean([e["r"] for e in self.ep_info_buffer]))
            self.logger.record("rollout/ep_len_mean", safe_mean([e["l"] for e in self.ep_info_buffer]))
        if self.ep_success_buffer:
            self.logger.record("rollout/success_rate", safe_mean(self.ep_success_buffer))
        self.logger.record("time/fps", fps)
        self.logger.record("time/time_elapsed", int(elapsed), exclude="tensorboard")
        self.logger.record("time/total_timesteps", self.num_timesteps, exclude="tensorboard")
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.dump(step=self.num_timesteps)

    # ------------------------------------------------------------------ persistence
    @staticmethod
    def _resolve(path: str | os.PathLike, must_exist: bool = False) -> Path:
        p = Path(path)
        if p.suffix == "":
            p = p.with_suffix(".pt")
        if must_exist and not p.exists():
            if Path(path).exists():
                return Path(path)
            raise FileNotFoundError(
                f"No DreamerV3 checkpoint at {path} (also tried {p}); save one with model.save(path)"
            )
        return p

    def save(self, path: str | os.PathLike, exclude: Any = None, include: Any = None) -> None:
        """Save weights, optimiser states, counters and config (atomic: temporary file, then rename).

        A path without a suffix gets ``.pt``. The resolved config is also written as JSON next to
        the checkpoint (``<name>.config.json``). Both files are created with the process's umask.
        The replay is not included; see :meth:`save_replay`.
        """
        path = self._resolve(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        payload = {
            "format": _FORMAT,
            "algo": type(self).__name__,
            "policy_name": self.policy_name,
            "config": config_to_dict(self.cfg),
            "observation_space": space_to_data(self.observation_space),
            "action_space": space_to_data(self.action_space),
            "policy": self.policy.state_dict(),
            "model_opt": self.model_opt.state_dict(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "counters": {
                "num_timesteps": self.num_timesteps,
                "n_updates": self._n_updates,
                "episode_num": self._episode_num,
                "updates_due": self._updates_due,
                "seed": self.seed,
            },
            "rng": {
                "torch": torch.get_rng_state(),
                "numpy_replay": self.replay_buffer.rng.bit_generator.state,
            },
        }
        atomic_write(path, lambda f: torch.save(payload, f))
        config = {"algo": type(self).__name__, "policy": self.policy_name, **config_to_dict(self.cfg)}
        atomic_write(
            path.with_name(path.stem + ".config.json"),
            lambda f: f.write(json.dumps(config, indent=2).encode()),
        )

    @classmethod
    def load(
        cls,
        path: str | os.PathLike,
        env: GymEnv | None = None,
        device: torch.device | str = "auto",
        **kwargs: Any,
    ) -> DreamerV3:
        """Rebuild a saved agent.

        The file is read as data (:func:`load_weights`): a crafted checkpoint cannot run code.

        Args:
            path: Checkpoint written by :meth:`save` (``.pt`` is added when the suffix is missing).
            env: Env to continue training or evaluating on (must match the saved spaces).
            device: Device to load onto.
            **kwargs: Ignored SB3 ``load`` arguments (``custom_objects``, ``print_system_info``,
                ``force_reset``) are accepted for compatibility; anything else is an error.

        Returns:
            The agent with weights, optimiser states, counters and config restored.
        """
        allowed = {"custom_objects", "print_system_info", "force_reset"}
        bad = set(kwargs) - allowed
        if bad:
            raise TypeError(f"Unknown load argument(s) {sorted(bad)}; DreamerV3.load takes path, env, device")
        p = cls._resolve(path, must_exist=True)
        data = load_weights(p)
        saved = data["config"] if data["format"] != 1 else _config_from_format_1(data["config"])
        cfg = config_from_dict(saved, cls.config_class)
        model = cls(data["policy_name"], env=None, device=device, config=cfg, _init_setup_model=False)
        obs_space, act_space = data["observation_space"], data["action_space"]
        if data["format"] == _FORMAT:
            obs_space, act_space = space_from_data(obs_space), space_from_data(act_space)
        model.observation_space, model.action_space = obs_space, act_space
        model.n_envs = 1
        if env is not None:
            model.set_env(env)
        counters = data["counters"]
        model.seed = counters.get("seed")
        model._setup_model_for_load()
        model.policy.load_state_dict(data["policy"])
        model.model_opt.load_state_dict(data["model_opt"])
        model.actor_opt.load_state_dict(data["actor_opt"])
        model.critic_opt.load_state_dict(data["critic_opt"])
        model.num_timesteps = counters["num_timesteps"]
        model._n_updates = counters["n_updates"]
        model._episode_num = counters["episode_num"]
        model._updates_due = counters["updates_due"]
        torch.set_rng_state(data["rng"]["torch"])
        model.replay_buffer.rng.bit_generator.state = data["rng"]["numpy_replay"]
        return model

    def _setup_model_for_load(self) -> None:
        """Build networks and optimisers without reseeding (the checkpoint restores the RNG)."""
        seed, self.seed = self.seed, None
        try:
            self._setup_model()
        finally:
            self.seed = seed

    def set_env(self, env: GymEnv, force_reset: bool = True) -> None:
        """Attach an env (spaces must match) and rebuild the replay for its env count if needed."""
        super().set_env(env, force_reset=force_reset)
        self._act_state = None
        if self.replay_buffer is not None and self.replay_buffer.n_envs != self.n_envs:
            self.replay_buffer = Replay(
                self.cfg.replay_capacity, self.n_envs, self._replay_fields(), seed=self.seed
            )

    def save_replay(self, path: str | os.PathLike) -> Path:
        """Write the replay, atomically; the suffix of ``path`` picks the form.

        A ``.json`` path writes an incremental save (:meth:`Replay.save_chunks`): ``path`` is a
        small manifest and the steps go to compressed chunk files in ``replay/`` beside it; a
        later save to a manifest in the same folder writes only the chunks added since. Any other
        path writes one compressed ``.npz`` archive of the whole buffer (``.npz`` is added).
        """
        if Path(path).suffix == ".json":
            return self.replay_buffer.save_chunks(path)
        return self.replay_buffer.save(path)

    def load_replay(self, path: str | os.PathLike) -> None:
        """Load a replay written by :meth:`save_replay` (a ``.json`` manifest or an ``.npz`` archive)."""
        if Path(path).suffix == ".json":
            self.replay_buffer.load_chunks(path)
        else:
            self.replay_buffer.load(path)

    # SB3 names (CheckpointCallback(save_replay_buffer=True) calls these)
    save_replay_buffer = save_replay
    load_replay_buffer = load_replay

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return ["policy", "model_opt", "actor_opt", "critic_opt"], []

    def _excluded_save_params(self) -> list[str]:
        return [
            *super()._excluded_save_params(),
            *("model_opt", "actor_opt", "critic_opt", "_act_state", "_prefill_held", "_explore_held",
              "_metric_sums",
              "_metric_count"),
        ]

    @property
    def last_metrics(self) -> dict[str, float]:
        """The most recently logged training metrics: means over the updates of their log window."""
        return dict(self._last_metrics)
