"""The 11 Dreamer-family variants of the paper as presets of one agent.

Each variant is a set of switches on :class:`~dreamer_plugin.auxiliary.config.AuxConfig` (the
paper's ``tab:variant_summary`` and the loss weights and GRL strengths of ``tab:protocol``), never
a copy of the learner. A variant is named in one place, its row of :data:`VARIANTS`; its
SB3-shaped class (a subclass of :class:`AuxDreamer` that only fixes the switches in its size
presets), display name, report rank and actor-critic label are made from that row::

    from dreamer_plugin.variants import SemAdvAux
    model = SemAdvAux("CnnPolicy", env, seed=2)        # the paper's method, Sem+Adv-Aux
    model.learn(500_000)

Columns: A/C input, sem. proj., ctx., sem. roll., base adv., sem. adv., ctx town, RGB aug.,
lambda_sem, lambda_adv, gamma_max, context-town weight (Y = on, - = off).

| name | paper | A/C | proj | ctx | roll | b.adv | s.adv | ctown | aug | l_sem | l_adv | g_max | l_ctx |
| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |
| dreamer_std | Dreamer-Std | f_t | - | - | - | - | - | - | - | 0 | 0 | 0 | 0 |
| dreamer_aug | Dreamer-Aug | f_t | - | - | - | - | - | - | Y | 0 | 0 | 0 | 0 |
| dreamer_dann | Dreamer-DANN | f_t | - | - | - | Y | - | - | - | 0 | 1 | 1 | 0 |
| sem_adv_aux | Sem+Adv-Aux (Ours) | f_t | Y | Y | Y | - | Y | - | - | 0.3 | 1 | 1 | 0 |
| semsty_noloss | SemSty-NoLoss | f_t | Y | Y | - | - | - | - | - | 0 | 0 | 0 | 0 |
| sem_rollout_aux | Sem-Rollout-Aux | f_t | Y | Y | Y | - | - | - | - | 0.3 | 0 | 0 | 0 |
| full_aux | Full-Aux | f_t | Y | Y | Y | - | Y | Y | - | 0.3 | 1 | 1 | 1 |
| sem_adv_only | Sem-Adv-Aux | f_t | Y | Y | - | - | Y | - | - | 0 | 1 | 1 | 0 |
| policy_sem_noloss | Policy-Sem-NoLoss | s_t | Y | Y | - | - | - | - | - | 0 | 0 | 0 | 0 |
| small_grl_sem_policy | Small-GRL Sem. Policy | s_t | Y | Y | Y | - | Y | Y | - | 1.0 | 1 | 0.1 | 1 |
| large_grl_sem_policy | Large-GRL Sem. Policy | s_t | Y | Y | Y | - | Y | Y | - | 1.0 | 1 | 1 | 1 |

The actor and critic consume their feature detached from the world model (DreamerV3's rule), so
in ``policy_sem_noloss`` ``s_t`` is the randomly initialised, untrained ``P_sem(d_t)``: nothing
anchors it, which is what that ablation tests.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from .agent import DreamerV3
from .auxiliary.config import AuxConfig
from .auxiliary.module import PaperAuxiliaries, encoder_embed_dim
from .config import PRESETS
from .world_model import LossTerm

# the variant classes' names are added below, once the table has made them
__all__ = ["VariantSpec", "VARIANTS", "variant_overrides", "variant_class", "VARIANT_CLASSES", "AuxDreamer"]


@dataclass(frozen=True)
class VariantSpec:
    """The switches of one paper variant.

    Attributes:
        name: Preset name (as the CLI uses it).
        paper_name: The paper's name of the variant.
        class_name: Name of its SB3-shaped class in this module (importable:
            ``from dreamer_plugin.variants import SemAdvAux``; the entry points name it).
        results_row: Its row (0 = first) in the paper's results tables (``tab:town3_compact``,
            ``tab:town4_compact``); the CLI's report lists the variants in that order.
        ac_input: Actor-critic input, ``"f"`` (f_t) or ``"s"`` (s_t).
        sem_proj: Semantic projection.
        context: Causal context branch.
        sem_rollout: Semantic rollout supervision.
        base_adv: Town adversary on f_t.
        sem_adv: Town adversary on s_t.
        ctx_town: Context-side town classification.
        rgb_aug: RGB augmentation.
        lambda_sem: Weight of L_sem.
        lambda_adv: Weight of L_adv.
        gamma_max: Maximum GRL strength.
        lambda_ctx_town: Weight of the context town loss.
    """

    name: str
    paper_name: str
    class_name: str
    results_row: int
    ac_input: str
    sem_proj: bool
    context: bool
    sem_rollout: bool
    base_adv: bool
    sem_adv: bool
    ctx_town: bool
    rgb_aug: bool
    lambda_sem: float
    lambda_adv: float
    gamma_max: float
    lambda_ctx_town: float

    def overrides(self) -> dict[str, Any]:
        """The :class:`~dreamer_plugin.auxiliary.config.AuxConfig` fields this variant sets."""
        return dict(
            ac_input=self.ac_input,
            sem_proj=self.sem_proj,
            context=self.context,
            sem_rollout=self.sem_rollout,
            adv_input="f" if self.base_adv else "s" if self.sem_adv else "none",
            ctx_town=self.ctx_town,
            augment=self.rgb_aug,
            lambda_sem=self.lambda_sem,
            lambda_adv=self.lambda_adv,
            gamma_max=self.gamma_max,
            lambda_ctx_town=self.lambda_ctx_town,
        )


#: The paper's variants, in the order of its ``tab:variant_summary``: the one place a variant is named.
# fmt: off
VARIANTS: dict[str, VariantSpec] = {v.name: v for v in (
    # name, paper name, class, results row,
    #     A/C, proj, ctx, roll, base adv, sem adv, ctx town, RGB aug, lambda_sem, lambda_adv, gamma_max, l_ctx
    VariantSpec("dreamer_std", "Dreamer-Std", "DreamerStd", 3,
                "f", False, False, False, False, False, False, False, 0.0, 0.0, 0.0, 0.0),
    VariantSpec("dreamer_aug", "Dreamer-Aug", "DreamerAug", 1,
                "f", False, False, False, False, False, False, True, 0.0, 0.0, 0.0, 0.0),
    VariantSpec("dreamer_dann", "Dreamer-DANN", "DreamerDANN", 2,
                "f", False, False, False, True, False, False, False, 0.0, 1.0, 1.0, 0.0),
    VariantSpec("sem_adv_aux", "Sem+Adv-Aux (Ours)", "SemAdvAux", 0,
                "f", True, True, True, False, True, False, False, 0.3, 1.0, 1.0, 0.0),
    VariantSpec("semsty_noloss", "SemSty-NoLoss", "SemStyNoLoss", 6,
                "f", True, True, False, False, False, False, False, 0.0, 0.0, 0.0, 0.0),
    VariantSpec("sem_rollout_aux", "Sem-Rollout-Aux", "SemRolloutAux", 4,
                "f", True, True, True, False, False, False, False, 0.3, 0.0, 0.0, 0.0),
    VariantSpec("full_aux", "Full-Aux", "FullAux", 7,
                "f", True, True, True, False, True, True, False, 0.3, 1.0, 1.0, 1.0),
    VariantSpec("sem_adv_only", "Sem-Adv-Aux", "SemAdvOnly", 5,
                "f", True, True, False, False, True, False, False, 0.0, 1.0, 1.0, 0.0),
    VariantSpec("policy_sem_noloss", "Policy-Sem-NoLoss", "PolicySemNoLoss", 8,
                "s", True, True, False, False, False, False, False, 0.0, 0.0, 0.0, 0.0),
    VariantSpec("small_grl_sem_policy", "Small-GRL Semantic Policy", "SmallGRLSemPolicy", 9,
                "s", True, True, True, False, True, True, False, 1.0, 1.0, 0.1, 1.0),
    VariantSpec("large_grl_sem_policy", "Large-GRL Semantic Policy", "LargeGRLSemPolicy", 10,
                "s", True, True, True, False, True, True, False, 1.0, 1.0, 1.0, 1.0),
)}
# fmt: on


def variant_overrides(name: str) -> dict[str, Any]:
    """The config fields of variant ``name``.

    Raises:
        ValueError: If ``name`` is not a variant (the message lists them).
    """
    if name not in VARIANTS:
        raise ValueError(f"Unknown variant {name!r}; choose one of: {', '.join(VARIANTS)}")
    return VARIANTS[name].overrides()


def _variant_presets(name: str | None) -> dict[str, dict[str, Any]]:
    """The learner's size presets with the variant's switches folded into each.

    Every size of every variant bootstraps its lambda-returns from the slow target critic V^-, as
    the paper writes the return (the plain learner's presets keep DreamerV3 2023's live critic).
    """
    switches = {} if name is None else variant_overrides(name)
    return {size: {**values, "return_bootstrap": "slow", **switches} for size, values in PRESETS.items()}


class AuxDreamer(DreamerV3):
    """DreamerV3 with the paper's auxiliary branches, configured by :class:`AuxConfig` fields.

    Takes every argument of :class:`~dreamer_plugin.agent.DreamerV3`; ``**overrides`` may set any
    :class:`~dreamer_plugin.auxiliary.config.AuxConfig` field too (``sem_proj=True``,
    ``lambda_sem=0.3``, ``clip_pretrained=None``, ...). The variant classes made from
    :data:`VARIANTS` fix the paper's switches in their size presets; overrides still apply on top.

    Class attributes (the CLI's registry reads the last three):
        variant: The variant's name in :data:`VARIANTS` (None here).
        display_name: The report's label, the paper's name of the variant.
        ac_input: The report's actor-critic group, ``"f_t"`` or ``"s_t"`` (the variant's default
            ``ac_input``; an override does not change the label).
        report_rank: The variant's row of the paper's results tables.
    """

    config_class: ClassVar[type[AuxConfig]] = AuxConfig
    presets: ClassVar[dict[str, dict[str, Any]]] = _variant_presets(None)
    variant: ClassVar[str | None] = None
    display_name: ClassVar[str] = "Dreamer (auxiliaries by config)"
    ac_input: ClassVar[str] = "f_t"
    report_rank: ClassVar[int | None] = None

    def build_terms(self) -> list[LossTerm]:
        """One :class:`PaperAuxiliaries` term when any auxiliary branch is on, else none."""
        if not self.cfg.has_aux:
            return []
        self._clip_pending: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._clip_inflight: tuple[np.ndarray, np.ndarray, Future] | None = None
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

    # ----- batched OpenCLIP targets -----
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
        self._clip_pending.append((rows, positions, np.array(frames, copy=True)))
        queued = sum(len(r) for r, _, _ in self._clip_pending)
        if queued < min(self.cfg.clip_batch_size, self.replay_buffer.cap):
            return
        if not self.cfg.clip_pipeline:
            self.flush_clip_targets()
            return
        # pipelined: the previous batch's targets land now, this batch is embedded in the background
        self._collect_clip_targets()
        rows, positions, frames = self._take_clip_pending()
        self._clip_inflight = (rows, positions, _clip_worker().submit(aux.embedder.embed, frames))

    def _take_clip_pending(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The queued (replay rows, positions, frames), concatenated; empties the queue."""
        pending, self._clip_pending = self._clip_pending, []
        return tuple(np.concatenate(part) for part in zip(*pending, strict=True))  # type: ignore[return-value]

    def _collect_clip_targets(self) -> int:
        """Wait for the batch being embedded in the background (if any) and write it into replay."""
        inflight, self._clip_inflight = getattr(self, "_clip_inflight", None), None
        if inflight is None:
            return 0
        rows, positions, future = inflight
        embeds = future.result()  # re-raises an error of the embedding here, in the agent's thread
        self.replay_buffer.data["clip_embed"][rows, positions] = embeds
        return len(embeds)

    def flush_clip_targets(self) -> int:
        """Embed every queued frame and write it into replay, with any batch in the background.

        Called automatically whenever ``clip_batch_size`` frames are queued (without
        ``clip_pipeline``), at the end of :meth:`learn` and before :meth:`save_replay`. Until
        then the newest steps carry no target (an all-zero row), and the semantic loss skips them.

        Returns:
            The number of frames written.
        """
        written = self._collect_clip_targets()
        aux = self.auxiliaries
        if not getattr(self, "_clip_pending", []) or aux is None:
            return written
        rows, positions, frames = self._take_clip_pending()
        self.replay_buffer.data["clip_embed"][rows, positions] = aux.embedder.embed(frames)
        return written + len(frames)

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


_CLIP_WORKER: ThreadPoolExecutor | None = None


def _clip_worker() -> ThreadPoolExecutor:
    """The process's one OpenCLIP thread (``clip_pipeline``); PyTorch releases the GIL in its ops."""
    global _CLIP_WORKER
    if _CLIP_WORKER is None:
        _CLIP_WORKER = ThreadPoolExecutor(max_workers=1, thread_name_prefix="openclip")
    return _CLIP_WORKER


def _variant_class(spec: VariantSpec) -> type[AuxDreamer]:
    """The SB3-shaped class of one variant: :class:`AuxDreamer` with the variant's presets.

    It is a module-level class of this module under ``spec.class_name``, so pickle, SB3-style
    ``load`` and the entry points find it by name.
    """
    doc = (
        f"The paper's {spec.paper_name} (variant ``{spec.name}``).\n\n"
        f"    Example: ``{spec.class_name}(\"CnnPolicy\", env, seed=2)``; takes every argument of "
        ":class:`AuxDreamer`.\n    "
    )
    attrs = dict(
        __module__=__name__,
        __qualname__=spec.class_name,
        __doc__=doc,
        variant=spec.name,
        display_name=spec.paper_name,
        ac_input=f"{spec.ac_input}_t",
        report_rank=spec.results_row,
        presets=_variant_presets(spec.name),
    )
    return type(spec.class_name, (AuxDreamer,), attrs)


#: Variant name -> its SB3-shaped class (``DreamerStd``, ..., ``LargeGRLSemPolicy``).
VARIANT_CLASSES: dict[str, type[AuxDreamer]] = {name: _variant_class(spec) for name, spec in VARIANTS.items()}
globals().update({cls.__name__: cls for cls in VARIANT_CLASSES.values()})
__all__ += [cls.__name__ for cls in VARIANT_CLASSES.values()]


def variant_class(name: str) -> type[AuxDreamer]:
    """The SB3-shaped class of variant ``name``.

    Raises:
        ValueError: If ``name`` is not a variant (the message lists them).
    """
    if name not in VARIANT_CLASSES:
        raise ValueError(f"Unknown variant {name!r}; choose one of: {', '.join(VARIANT_CLASSES)}")
    return VARIANT_CLASSES[name]
