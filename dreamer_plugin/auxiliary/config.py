"""Configuration of the paper's auxiliaries: :class:`AuxConfig`, a :class:`DreamerConfig` subclass.

Every switch of the paper's component table (``tab:variant_summary``) is a field here, next to
the learner's own (``ac_input`` selects the actor-critic input; ``augment`` is RGB
augmentation). Build it like the learner's config, with unknown keys rejected::

    from dreamer_plugin.config import make_config
    cfg = make_config("debug", config_class=AuxConfig, sem_proj=True, context=True, sem_rollout=True,
                      lambda_sem=0.3, adv_input="s", lambda_adv=1.0, gamma_max=1.0)

The 11 paper variants are switch settings of it, one row each of :mod:`dreamer_plugin.variants`.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..config import DreamerConfig
from .clip_targets import MODEL_NAME, PRETRAINED_TAG

__all__ = ["AuxConfig"]

_ADV_INPUTS = ("none", "f", "s")
_PROBE_INPUTS = ("auto", "none", "f", "s")


@dataclass(frozen=True)
class AuxConfig(DreamerConfig):
    """DreamerV3 settings plus the paper's auxiliary branches.

    Branches (the paper's component switches):
        sem_proj: Semantic projection ``s_t = P_sem(d_t)`` (the "Sem. proj." column).
        context: Causal context ``c_t = M_ctx(EMA(e_t))`` (the "Ctx." column).
        sem_rollout: Semantic rollout supervision on OpenCLIP targets ("Sem. roll."); needs
            ``sem_proj`` and ``context`` and image observations.
        adv_input: Town adversary input: ``"none"``, ``"f"`` (f_t, the "Base adv." column,
            Dreamer-DANN) or ``"s"`` (s_t, the "Sem. adv." column).
        ctx_town: Context-side town classification on ``c_t`` ("Ctx town"); needs ``context``.

    Loss weights and GRL:
        lambda_sem: Weight of ``L_sem`` (the paper: 0.3 for the auxiliary rollout variants, 1.0
            for the semantic-policy GRL variants).
        lambda_adv: Weight of ``L_adv`` (1.0 when the adversary is on).
        gamma_max: Maximum gradient-reversal strength of the DANN schedule (1.0; 0.1 for
            Small-GRL; 0 without adversary).
        lambda_ctx_town: Weight of the context-side town loss (1.0 where enabled).

    Sizes:
        sem_dim: Size of ``s_t`` (512).
        ctx_dim: Size of ``c_t`` (512).
        aux_hidden: Hidden units of ``P_sem``, ``M_ctx`` and ``q_h`` (512).
        adv_hidden: Hidden units of ``D_adv`` and of the context town head (256).
        ctx_alpha: EMA coefficient of the context branch (0.9).
        horizons: Semantic rollout horizons ``H`` (1, 2, 3, 4, 5).
        num_towns: Source towns in the label space (2: Town05, Town06).

    Diagnostics:
        probe_input: Feature of the detached source-town predictability probe: ``"auto"`` (the
            adversary's input, none without adversary), ``"none"``, ``"f"`` or ``"s"``.
        probe_lr: Learning rate of the probe's own Adam.

    OpenCLIP targets:
        clip_model: OpenCLIP architecture (``ViT-B-32``).
        clip_pretrained: Pretrained tag (``laion2b_s34b_b79k``), or ``None`` for a randomly
            initialised model (tests and offline smoke runs only: the targets carry no semantics).
        clip_weights: Local checkpoint file (else ``$TOWN_GYM_OPENCLIP_WEIGHTS``).
        clip_cache_dir: Local folder with the checkpoint or a hub cache (else
            ``$TOWN_GYM_OPENCLIP_CACHE``).
        clip_device: Device of the OpenCLIP encoder (``"cpu"``, ``"cuda"``; ``"auto"`` = the
            agent's device).
        clip_batch_size: Frames per OpenCLIP forward pass.
        clip_pipeline: Embed each full batch of frames in a background thread while the agent
            acts and learns (a second CPU core, or the GPU beside the host's work). The batch's
            targets enter replay when the next batch is queued or at any flush, a fixed point of
            the run, so runs stay reproducible; they land ``clip_batch_size`` steps later than
            without it (the semantic loss skips steps without a target). Needs
            ``replay_capacity >= 2 * clip_batch_size`` so that no embedded slot is overwritten
            before its target is written.
        clip_obs_key: Observation key of the camera frame to embed (``None``: the only image key,
            or ``"camera"`` when there are several).
    """

    sem_proj: bool = False
    context: bool = False
    sem_rollout: bool = False
    adv_input: str = "none"
    ctx_town: bool = False
    lambda_sem: float = 0.0
    lambda_adv: float = 0.0
    gamma_max: float = 0.0
    lambda_ctx_town: float = 0.0
    sem_dim: int = 512
    ctx_dim: int = 512
    aux_hidden: int = 512
    adv_hidden: int = 256
    ctx_alpha: float = 0.9
    horizons: tuple[int, ...] = (1, 2, 3, 4, 5)
    num_towns: int = 2
    probe_input: str = "auto"
    probe_lr: float = 1e-2
    clip_model: str = MODEL_NAME
    clip_pretrained: str | None = PRETRAINED_TAG
    clip_weights: str | None = None
    clip_cache_dir: str | None = None
    clip_device: str = "auto"
    clip_batch_size: int = 64
    clip_pipeline: bool = False
    clip_obs_key: str | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "horizons", tuple(int(h) for h in self.horizons))
        if not self.horizons or min(self.horizons) < 1 or len(set(self.horizons)) != len(self.horizons):
            raise ValueError(f"AuxConfig.horizons must be distinct positive integers, got {self.horizons}")
        if self.adv_input not in _ADV_INPUTS:
            raise ValueError(f"AuxConfig.adv_input must be one of {_ADV_INPUTS}, got {self.adv_input!r}")
        if self.probe_input not in _PROBE_INPUTS:
            raise ValueError(
                f"AuxConfig.probe_input must be one of {_PROBE_INPUTS}, got {self.probe_input!r}"
            )
        if self.ac_input not in ("f", "s"):
            raise ValueError(f"AuxConfig.ac_input must be 'f' (f_t) or 's' (s_t), got {self.ac_input!r}")
        needs_sem = {
            "sem_rollout": self.sem_rollout,
            "adv_input='s'": self.adv_input == "s",
            "ac_input='s'": self.ac_input == "s",
            "probe_input='s'": self.probe_input == "s",
        }
        for what, on in needs_sem.items():
            if on and not self.sem_proj:
                raise ValueError(f"AuxConfig: {what} needs the semantic projection; set sem_proj=True")
        if (self.sem_rollout or self.ctx_town) and not self.context:
            raise ValueError("AuxConfig: sem_rollout and ctx_town need the context branch; set context=True")
        for name in ("lambda_sem", "lambda_adv", "gamma_max", "lambda_ctx_town", "probe_lr"):
            if getattr(self, name) < 0:
                raise ValueError(f"AuxConfig.{name} must be >= 0, got {getattr(self, name)}")
        for name in ("sem_dim", "ctx_dim", "aux_hidden", "adv_hidden", "clip_batch_size"):
            if getattr(self, name) <= 0:
                raise ValueError(f"AuxConfig.{name} must be > 0, got {getattr(self, name)}")
        if self.clip_pipeline and self.replay_capacity < 2 * self.clip_batch_size:
            raise ValueError(
                f"AuxConfig.clip_pipeline needs replay_capacity >= 2 * clip_batch_size "
                f"({2 * self.clip_batch_size}), got {self.replay_capacity}; lower clip_batch_size or "
                "set clip_pipeline=False"
            )
        if self.num_towns < 2:
            raise ValueError(f"AuxConfig.num_towns must be >= 2, got {self.num_towns}")
        if not 0.0 <= self.ctx_alpha < 1.0:
            raise ValueError(f"AuxConfig.ctx_alpha must be in [0, 1), got {self.ctx_alpha}")

    @property
    def adversarial(self) -> bool:
        """Whether the town adversary is on."""
        return self.adv_input != "none"

    @property
    def probe_feature(self) -> str:
        """The probed feature (``"none"``, ``"f"`` or ``"s"``) after resolving ``"auto"``."""
        return self.adv_input if self.probe_input == "auto" else self.probe_input

    @property
    def needs_town_labels(self) -> bool:
        """Whether replay must carry source-town labels."""
        return self.adversarial or self.ctx_town or self.probe_feature != "none"

    @property
    def needs_clip(self) -> bool:
        """Whether replay must carry OpenCLIP embeddings."""
        return self.sem_rollout

    @property
    def has_aux(self) -> bool:
        """Whether any auxiliary module exists (otherwise the agent is the plain learner)."""
        return (
            self.sem_proj or self.context or self.adversarial or self.ctx_town or self.probe_feature != "none"
        )
