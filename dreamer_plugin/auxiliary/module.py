"""The paper's auxiliaries as one loss term of the learner's world model.

:class:`PaperAuxiliaries` plugs into the learner's extension point
(:class:`dreamer_plugin.world_model.LossTerm`): the world model owns it, trains its parameters
with the model optimiser, adds its (weighted) losses to the model loss and logs its metrics
under ``aux/``. With an :class:`~dreamer_plugin.auxiliary.config.AuxConfig` it builds only the
branches that are switched on:

- ``P_sem`` (``sem_proj``) and the actor-critic feature ``"s"`` (``ac_input="s"``);
- ``M_ctx`` on the causal EMA of encoder embeddings (``context``);
- the semantic rollout heads ``q_h`` and ``lambda_sem * L_sem`` (``sem_rollout``), with the
  OpenCLIP target of each step stored in replay as the field ``clip_embed``;
- ``lambda_adv * L_adv`` through ``D_adv(GRL_gamma(x))`` on ``s_t`` or ``f_t`` (``adv_input``),
  ``gamma = dann_gamma(progress, gamma_max)``;
- ``lambda_ctx_town * CE(head(c_t), town)`` (``ctx_town``);
- the detached predictability probe on the adversary's input (``probe_input``).

Town labels are stored as ``town_label`` (int64) and ``town_mask`` (float32, 1 where a label was
recorded) from ``info["domain_label"]``; a held-out town raises
:class:`~dreamer_plugin.auxiliary.domain.HeldOutTownError`.

Logged metrics (all under ``aux/``): ``loss_sem``, ``loss_adv``, ``loss_ctx_town`` (weighted, as
added to the model loss), ``sem``, ``adv``, ``ctx_town`` (unweighted), ``gamma``, ``adv_acc``,
``ctx_town_acc``, ``probe_acc``, ``probe_gain``, and per horizon ``sem_loss_h{h}`` and
``sem_valid_h{h}``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from gymnasium import spaces

from ..nets import init_stream
from ..rssm import State
from ..world_model import FieldSpec, LossTerm, PosteriorContext, TermOutput
from .clip_targets import EMBED_DIM, OpenClipEmbedder
from .config import AuxConfig
from .context import causal_ema
from .domain import PredictabilityProbe, TownAdversary, domain_label_from_info, masked_cross_entropy
from .grl import dann_gamma
from .heads import ContextModule, HorizonHeads, SemanticProjection, TownClassifier
from .semantic_rollout import semantic_rollout_loss

__all__ = ["PaperAuxiliaries", "image_key", "encoder_embed_dim"]

CLIP_FIELD, LABEL_FIELD, MASK_FIELD = "clip_embed", "town_label", "town_mask"


def image_key(obs_space: spaces.Space, preferred: str | None = None) -> str:
    """The observation key of the camera frame that OpenCLIP embeds.

    Args:
        obs_space: The agent's observation space.
        preferred: Key asked for (``AuxConfig.clip_obs_key``), or ``None``.

    Returns:
        ``"obs"`` for a single image space, else the Dict key.

    Raises:
        ValueError: If the space has no uint8 RGB image (semantic rollout needs camera frames).
    """
    items = list(obs_space.spaces.items()) if isinstance(obs_space, spaces.Dict) else [("obs", obs_space)]
    images = [
        k
        for k, s in items
        if isinstance(s, spaces.Box)
        and s.dtype == np.uint8
        and len(s.shape) == 3
        and 3 in (s.shape[0], s.shape[-1])
    ]
    if preferred is not None:
        if preferred not in images:
            raise ValueError(
                f"clip_obs_key={preferred!r} is not an RGB image observation; image keys: {images}"
            )
        return preferred
    if not images:
        raise ValueError(
            "semantic rollout supervision needs RGB camera observations for its OpenCLIP targets, but the "
            f"observation space {obs_space} has none. Use a camera observation (town_gym: "
            "observation='camera' or 'dict'), or a variant without semantic rollout (dreamer_std, "
            "dreamer_aug, dreamer_dann, semsty_noloss, sem_adv_only, policy_sem_noloss)."
        )
    if len(images) > 1:
        if "camera" in images:
            return "camera"
        raise ValueError(f"several image observations {images}; choose the one to embed with clip_obs_key")
    return images[0]


class PaperAuxiliaries(LossTerm):
    """Semantic projection, context, semantic rollout, town adversary, context town head, probe.

    Args:
        cfg: The agent's configuration.
        embed_dim: Size of the world model's encoder embedding ``e_t``.
        obs_space: The agent's observation space (to find the camera frame for OpenCLIP).
        embedder: An OpenCLIP embedder to use instead of building one from ``cfg`` (shared
            between agents, or injected by tests).
        defer_clip: Leave ``clip_embed`` out of :meth:`record`; the owner (``AuxDreamer``) then
            embeds the stored frames later in batches of ``clip_batch_size`` and writes them into
            replay. Steps without an embedding yet are never used as targets.
    """

    name = "aux"

    def __init__(
        self,
        cfg: AuxConfig,
        embed_dim: int,
        obs_space: spaces.Space,
        embedder: OpenClipEmbedder | None = None,
        defer_clip: bool = False,
    ) -> None:
        super().__init__()
        if not isinstance(cfg, AuxConfig):
            raise TypeError(f"PaperAuxiliaries needs an AuxConfig, got {type(cfg).__name__}")
        self.cfg = cfg
        feat_dim = cfg.deter + cfg.stoch * cfg.classes
        dims = {"s": cfg.sem_dim, "f": feat_dim}
        # each branch initialises from its own stream of the current seed, so switching one branch
        # on or off leaves every other branch's (and the learner's) initial weights unchanged
        base = torch.initial_seed()

        def build(name: str, on: bool, make):
            if not on:
                return None
            with init_stream(base, f"aux/{name}"):
                return make()

        self.p_sem = build(
            "p_sem", cfg.sem_proj, lambda: SemanticProjection(cfg.deter, cfg.aux_hidden, cfg.sem_dim)
        )
        self.m_ctx = build(
            "m_ctx", cfg.context, lambda: ContextModule(embed_dim, cfg.aux_hidden, cfg.ctx_dim)
        )
        self.q_heads = build(
            "q_heads",
            cfg.sem_rollout,
            lambda: HorizonHeads(cfg.horizons, cfg.sem_dim, cfg.ctx_dim, EMBED_DIM, cfg.aux_hidden),
        )
        self.adversary = build(
            "adversary",
            cfg.adversarial,
            lambda: TownAdversary(dims[cfg.adv_input], cfg.adv_hidden, cfg.num_towns),
        )
        self.ctx_town_head = build(
            "ctx_town_head", cfg.ctx_town, lambda: TownClassifier(cfg.ctx_dim, cfg.adv_hidden, cfg.num_towns)
        )
        probe = cfg.probe_feature
        self.probe = build(
            "probe", probe != "none", lambda: PredictabilityProbe(dims[probe], cfg.num_towns, cfg.probe_lr)
        )
        self.clip_key = image_key(obs_space, cfg.clip_obs_key) if cfg.needs_clip else None
        # a plain attribute, not a submodule: never optimised, never saved in the agent's checkpoints
        self._embedder = embedder
        self.defer_clip = bool(defer_clip)

    # ----- replay fields -----
    def replay_fields(self) -> dict[str, FieldSpec]:
        """``clip_embed`` (512 float16) and/or ``town_label`` / ``town_mask``, as the branches need."""
        out: dict[str, FieldSpec] = {}
        if self.cfg.needs_clip:
            out[CLIP_FIELD] = FieldSpec((EMBED_DIM,), "float16")
        if self.cfg.needs_town_labels:
            out[LABEL_FIELD] = FieldSpec((), "int64")
            out[MASK_FIELD] = FieldSpec((), "float32")
        return out

    @property
    def embedder(self) -> OpenClipEmbedder:
        """The frozen OpenCLIP encoder, built on first use from the configuration."""
        if self._embedder is None:
            cfg = self.cfg
            device = cfg.clip_device
            if device == "auto":
                device = "cuda" if torch.cuda.is_available() else "cpu"
            self._embedder = OpenClipEmbedder(
                cfg.clip_pretrained,
                cfg.clip_weights,
                cfg.clip_cache_dir,
                device,
                cfg.clip_batch_size,
                cfg.clip_model,
            )
        return self._embedder

    def set_embedder(self, embedder: OpenClipEmbedder) -> None:
        """Use ``embedder`` (e.g. one shared by several agents) instead of building one."""
        if not isinstance(embedder, OpenClipEmbedder):
            raise TypeError(f"expected an OpenClipEmbedder, got {type(embedder).__name__}")
        self._embedder = embedder

    def record(self, obs: dict[str, np.ndarray], infos: Sequence[dict[str, Any]]) -> dict[str, np.ndarray]:
        """OpenCLIP embeddings of the step's camera frames and the source-town labels."""
        out: dict[str, np.ndarray] = {}
        if self.clip_key is not None and not self.defer_clip:
            out[CLIP_FIELD] = self.embedder.embed(np.asarray(obs[self.clip_key]))
        if self.cfg.needs_town_labels:
            out[LABEL_FIELD] = np.array([domain_label_from_info(info) for info in infos], dtype=np.int64)
            out[MASK_FIELD] = np.ones(len(infos), dtype=np.float32)
        return out

    # ----- actor-critic feature -----
    def features(self) -> dict[str, int]:
        """``"s"`` (the semantic feature) when the semantic projection exists."""
        return {"s": self.cfg.sem_dim} if self.p_sem is not None else {}

    def feature(self, name: str, state: State) -> torch.Tensor:
        """``s = P_sem(d)`` for RSSM states of any leading shape."""
        if name != "s" or self.p_sem is None:
            return super().feature(name, state)
        return self.p_sem(state.deter)

    # ----- losses -----
    def forward(self, ctx: PosteriorContext) -> TermOutput:
        """The weighted auxiliary losses and their metrics for one world-model update."""
        cfg = self.cfg
        out = TermOutput()
        gamma = dann_gamma(ctx.progress, cfg.gamma_max)
        sem_used = "s" in (cfg.adv_input, cfg.probe_feature)
        sem = self.p_sem(ctx.post.deter) if self.p_sem is not None and sem_used else None
        needs_ctx = self.q_heads is not None or self.ctx_town_head is not None
        context = (
            self.m_ctx(causal_ema(ctx.embed, ctx.is_first, cfg.ctx_alpha))
            if self.m_ctx is not None and needs_ctx
            else None
        )
        if cfg.needs_town_labels:
            labels = ctx.batch[LABEL_FIELD].long()
            mask = ctx.batch[MASK_FIELD].float()
        if self.q_heads is not None:
            targets = ctx.batch[CLIP_FIELD].float()
            rollout = ctx.world_model.rssm.rollout_logged(
                ctx.post, ctx.batch["action"], ctx.is_first, max(cfg.horizons)
            )
            # steps whose target was never recorded (all-zero rows) never serve as a target
            has_target = (targets.norm(dim=-1) > 0.5).to(rollout.mask.dtype)
            length = has_target.shape[1]
            steps = torch.arange(length, device=has_target.device)
            shifted = torch.stack(
                [
                    has_target[:, (steps + h).clamp(max=length - 1)]
                    for h in range(1, rollout.mask.shape[0] + 1)
                ]
            )
            l_sem, sem_metrics = semantic_rollout_loss(
                rollout.states.deter,
                rollout.mask * shifted,
                context,
                targets,
                cfg.horizons,
                self.p_sem,
                self.q_heads,
            )
            out.losses["sem"] = cfg.lambda_sem * l_sem
            out.metrics["sem"] = l_sem.detach()
            out.metrics.update(sem_metrics)
        if self.adversary is not None or self.probe is not None:
            inputs = {"s": sem, "f": ctx.feat}
        if self.adversary is not None:
            l_adv, acc = self.adversary(inputs[cfg.adv_input], labels, mask, gamma)
            out.losses["adv"] = cfg.lambda_adv * l_adv
            out.metrics["adv"] = l_adv.detach()
            out.metrics["adv_acc"] = acc
        if self.ctx_town_head is not None:
            l_ctx, acc = masked_cross_entropy(self.ctx_town_head(context), labels, mask)
            out.losses["ctx_town"] = cfg.lambda_ctx_town * l_ctx
            out.metrics["ctx_town"] = l_ctx.detach()
            out.metrics["ctx_town_acc"] = acc
        if self.probe is not None:
            out.metrics.update(self.probe.update(inputs[cfg.probe_feature].detach(), labels, mask))
        out.metrics["gamma"] = gamma
        return out


def encoder_embed_dim(obs_space: spaces.Space, cfg: AuxConfig) -> int:
    """Size of the world model's encoder embedding ``e_t`` for ``obs_space`` (the input of ``M_ctx``).

    Built as the learner's :class:`~dreamer_plugin.world_model.WorldModel` builds its encoders, on
    the meta device (no memory), from the keys ``cfg.encoder_keys`` selects. A mismatch with the
    real embedding is caught on the first update by ``M_ctx``'s input check.
    """
    from ..nets import MLP, ConvEncoder
    from ..world_model import ObsLayout

    layout, _ = ObsLayout.for_model(obs_space, cfg)
    dim = 0
    with torch.device("meta"):
        if layout.image_shape is not None:
            c, h, w = layout.image_shape
            dim += ConvEncoder(c, (h, w), cfg.cnn_depth, cfg.cnn_minres).out_dim
        if sum(layout.vector_dims):
            dim += MLP(sum(layout.vector_dims), None, cfg.mlp_layers, cfg.units).out_dim
    return dim
