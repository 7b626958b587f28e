"""The paper's auxiliary branches for the DreamerV3 learner ("Dreaming Across Towns").

- :mod:`.grl`: gradient reversal and the DANN schedule ``gamma(p)``.
- :mod:`.heads`: ``P_sem``, ``M_ctx``, the horizon heads ``q_h``, ``D_adv`` and the context
  town head.
- :mod:`.context`: the episode-reset causal EMA of encoder embeddings.
- :mod:`.semantic_rollout`: the masked multi-horizon cosine loss ``L_sem``.
- :mod:`.domain`: source-town labels (held-out towns rejected), the town adversary, the
  predictability probe.
- :mod:`.clip_targets`: frozen OpenCLIP ViT-B-32 (``laion2b_s34b_b79k``) targets from local weights.
- :mod:`.config`: :class:`AuxConfig`, every switch of the paper's component table.
- :mod:`.module`: :class:`PaperAuxiliaries`, all of the above as one learner ``LossTerm``.
- :mod:`.clip_batches`: :class:`~.clip_batches.ClipTargetQueue`, OpenCLIP targets embedded in
  batches (queue, background thread, flush) and written into replay.
- :mod:`.agent`: :class:`~.agent.AuxDreamer`, the learner with that term, base of every variant.
- :mod:`.diagnostics`: the paper's source-training diagnostic figure from ``progress.csv`` logs.

The 11 paper variants are the rows of :mod:`dreamer_plugin.variants`. See ``docs/auxiliaries.md``.
"""

from .clip_targets import (
    ENV_CACHE,
    ENV_WEIGHTS,
    MODEL_NAME,
    PRETRAINED_TAG,
    OpenClipEmbedder,
    OpenClipWeightsNotFound,
    resolve_openclip_weights,
)
from .config import AuxConfig
from .context import causal_ema
from .domain import (
    DOMAIN_LABELS,
    HeldOutTownError,
    PredictabilityProbe,
    TownAdversary,
    check_domain_labels,
    domain_label_from_info,
)
from .grl import dann_gamma, grad_reverse
from .heads import ContextModule, HorizonHeads, SemanticProjection, TownClassifier
from .module import PaperAuxiliaries, encoder_embed_dim
from .semantic_rollout import episode_mask, semantic_rollout_loss

__all__ = [
    "AuxConfig", "PaperAuxiliaries", "encoder_embed_dim",
    "OpenClipEmbedder", "OpenClipWeightsNotFound", "resolve_openclip_weights", "MODEL_NAME", "PRETRAINED_TAG",
    "ENV_WEIGHTS", "ENV_CACHE",
    "grad_reverse", "dann_gamma", "causal_ema", "episode_mask", "semantic_rollout_loss",
    "SemanticProjection", "ContextModule", "HorizonHeads", "TownClassifier",
    "TownAdversary", "PredictabilityProbe", "HeldOutTownError", "domain_label_from_info",
    "check_domain_labels", "DOMAIN_LABELS",
]
