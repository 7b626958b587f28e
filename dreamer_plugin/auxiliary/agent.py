"""The learner with the paper's auxiliaries: :class:`AuxDreamer`, the base of every paper variant.

The 11 variants (:mod:`dreamer_plugin.variants`) are subclasses that only fix its switches.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ..agent import DreamerV3
from ..config import SIZES
from ..world_model import LossTerm
from .clip_batches import ClipTargetQueue
from .config import AuxConfig
from .module import PaperAuxiliaries, encoder_embed_dim

__all__ = ["AuxDreamer"]


class AuxDreamer(DreamerV3):
    """DreamerV3 with the paper's auxiliary branches, configured by :class:`AuxConfig` fields.

    Takes every argument of :class:`~dreamer_plugin.agent.DreamerV3`; ``**overrides`` may set any
    :class:`~dreamer_plugin.auxiliary.config.AuxConfig` field too (``sem_proj=True``,
    ``lambda_sem=0.3``, ``clip_pretrained=None``, ...). Every size bootstraps its lambda-returns
    from the slow target critic V^-, as the paper writes the return (the plain learner's smaller
    sizes keep DreamerV3 2023's live critic). The variant classes of
    :mod:`dreamer_plugin.variants` fix the paper's switches in each size; overrides still apply on
    top. OpenCLIP targets are embedded in batches (:class:`ClipTargetQueue`).

    Class attributes (the CLI's registry reads the last four):
        variant: The variant's name in :data:`~dreamer_plugin.variants.VARIANTS` (None here).
        display_name: The report's label, the paper's name of the variant.
        ac_input: The report's actor-critic group, ``"f_t"`` or ``"s_t"`` (the variant's default
            ``ac_input``; an override does not change the label).
        report_rank: The variant's row of the paper's results tables.
        sem_proj: Whether the variant has the semantic projection (its row's column; it picks the
            semantic branch's overrides of ``cli/hyperparams/dreamer.yaml``).
    """

    config_class: ClassVar[type[AuxConfig]] = AuxConfig
    sizes: ClassVar[dict[str, dict[str, Any]]] = {
        size: {**values, "return_bootstrap": "slow"} for size, values in SIZES.items()
    }
    variant: ClassVar[str | None] = None
    display_name: ClassVar[str] = "Dreamer (auxiliaries by config)"
    ac_input: ClassVar[str] = "f_t"
    report_rank: ClassVar[int | None] = None
    sem_proj: ClassVar[bool] = False

    def build_terms(self) -> list[LossTerm]:
        """One :class:`PaperAuxiliaries` term when any auxiliary branch is on, else none."""
        if not self.cfg.has_aux:
            return []
        self._clip_targets = ClipTargetQueue(self.cfg.clip_batch_size, self.cfg.clip_pipeline)
        return [
            PaperAuxiliaries(
                self.cfg,
                encoder_embed_dim(self.observation_space, self.cfg),
                self.observation_space,
                defer_clip=True,
            )
        ]

    @property
    def auxiliaries(self) -> PaperAuxiliaries | None:
        """The auxiliary term attached to the world model (``None`` for the plain variants)."""
        term = self.policy.wm.terms["aux"] if "aux" in self.policy.wm.terms else None
        return term if isinstance(term, PaperAuxiliaries) else None

    def _embed_clip(self, frames: np.ndarray) -> np.ndarray:
        return self.auxiliaries.embedder.embed(frames)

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
        """Store a step as the learner does, and queue its camera frame for batched embedding."""
        aux = self.auxiliaries
        if aux is None or aux.clip_key is None:
            return super()._store(obs, action, reward, is_first, is_terminal, infos, envs)
        rows = np.arange(self.replay_buffer.n_envs) if envs is None else np.asarray(envs)
        positions = self.replay_buffer.pos[rows].copy()
        super()._store(obs, action, reward, is_first, is_terminal, infos, envs)
        frames = obs[aux.clip_key] if isinstance(obs, dict) else obs
        frames = np.array(frames, copy=True)
        self._clip_targets.push(self.replay_buffer, self._embed_clip, rows, positions, frames)

    def flush_clip_targets(self) -> int:
        """Embed every queued frame and write it into replay, with any batch in the background.

        Called automatically whenever ``clip_batch_size`` frames are queued (without
        ``clip_pipeline``), at the end of :meth:`learn` and before :meth:`save_replay`. Until
        then the newest steps carry no target (an all-zero row), and the semantic loss skips them.

        Returns:
            The number of frames written.
        """
        queue = getattr(self, "_clip_targets", None)
        if queue is None or self.auxiliaries is None:
            return 0
        return queue.flush(self.replay_buffer, self._embed_clip)

    def save_replay(self, path: str | os.PathLike) -> Path:
        """As :meth:`DreamerV3.save_replay`, after embedding any queued frames."""
        self.flush_clip_targets()
        return super().save_replay(path)

    save_replay_buffer = save_replay

    def set_env(self, env: Any, force_reset: bool = True) -> None:
        """As :meth:`DreamerV3.set_env`, after embedding any queued frames (the replay may be rebuilt)."""
        if self.replay_buffer is not None:
            self.flush_clip_targets()
        super().set_env(env, force_reset=force_reset)

    def learn(self, total_timesteps: int, *args: Any, **kwargs: Any) -> AuxDreamer:
        """As :meth:`DreamerV3.learn`; loads OpenCLIP first so missing weights fail before any step."""
        aux = self.auxiliaries
        if aux is not None and aux.clip_key is not None:
            aux.embedder  # noqa: B018 - builds the frozen encoder or raises OpenClipWeightsNotFound
        try:
            return super().learn(total_timesteps, *args, **kwargs)
        finally:
            self.flush_clip_targets()
