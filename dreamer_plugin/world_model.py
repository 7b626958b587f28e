"""DreamerV3 world model (encoder, RSSM, decoder, reward and continue heads) and its extension point.

Extension point (used by the paper's auxiliaries): a :class:`LossTerm` is an ``nn.Module`` that the
world model owns and trains with its optimiser. Each update it receives a :class:`PosteriorContext`
(posterior sequence, embeddings, replay batch with any extra fields, episode starts, progress) and
returns named scalar losses, which are added to the model loss as they are, and metrics, which
are logged. A term can also declare extra per-step replay fields (and fill them from the
environment's observations and infos) and provide named features for the actor and critic
(selected with ``DreamerConfig.ac_input``).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3.common.preprocessing import is_image_space_channels_first
from torch import nn

from .augment import augment_images
from .config import DreamerConfig
from .nets import MLP, ConvDecoder, ConvEncoder, TwoHot, symlog
from .rssm import RSSM, State

__all__ = [
    "ObsLayout",
    "observation_keys",
    "select_keys",
    "FieldSpec",
    "PosteriorContext",
    "TermOutput",
    "LossTerm",
    "WorldModel",
    "action_dim",
]


@dataclass(frozen=True)
class FieldSpec:
    """An extra per-step replay field.

    Attributes:
        shape: Per-step shape (without batch and time).
        dtype: numpy dtype name, e.g. "float16", "int64", "bool".
        default: Value stored when no producer fills the field.
    """

    shape: tuple[int, ...]
    dtype: str
    default: float = 0.0


@dataclass
class TermOutput:
    """What a :class:`LossTerm` returns.

    Attributes:
        losses: Named scalar losses, already weighted; their sum is added to the model loss.
        metrics: Named scalars to log (tensors are detached and converted).
    """

    losses: dict[str, torch.Tensor] = field(default_factory=dict)
    metrics: dict[str, Any] = field(default_factory=dict)


@dataclass
class PosteriorContext:
    """Everything a loss term may need from one world-model update.

    Attributes:
        post: Posterior states (B, T, ...) with gradients (deter d_t, stoch z_t, logits).
        prior_logits: Prior log-probs of z_t, (B, T, stoch, classes).
        embed: Encoder embeddings e_t, (B, T, E), with gradients.
        feat: Model feature f_t = concat(d_t, z_t), (B, T, F).
        batch: The replay batch on the device, every field in its stored dtype: "obs/<key>"
            (images uint8 in [0, 255] in the observation space's layout, channel-first or -last:
            ``world_model.images(batch)`` gives them channel-first as float in [0, 1]; vectors
            float), "action" (B, T, A) taken at each step, "reward", "is_first", "is_terminal",
            and every registered extra field.
        is_first: (B, T) bool episode starts (the first step of every chunk is set).
        prev_action: (B, T, A) action before each step (zero where ``is_first``).
        progress: Training progress in [0, 1] (env steps done / total of this ``learn`` call).
        world_model: The world model (use ``world_model.rssm.rollout_logged`` for logged-action
            rollouts with episode-boundary masks).
    """

    post: State
    prior_logits: torch.Tensor
    embed: torch.Tensor
    feat: torch.Tensor
    batch: dict[str, torch.Tensor]
    is_first: torch.Tensor
    prev_action: torch.Tensor
    progress: float
    world_model: WorldModel


class LossTerm(nn.Module):
    """Base class of world-model extensions; override what you need.

    Attributes:
        name: Prefix of the term's logged losses and metrics.
    """

    name: str = "term"

    def replay_fields(self) -> dict[str, FieldSpec]:
        """Extra per-step replay fields this term needs, by name."""
        return {}

    def record(self, obs: dict[str, np.ndarray], infos: Sequence[dict[str, Any]]) -> dict[str, np.ndarray]:
        """Values of this term's replay fields for one vectorised step.

        Args:
            obs: Observations of the step, by key (``"obs"`` for a non-dict space), each
                (n_envs, ...), in the layout the env returns (terminal observations included).
            infos: The step's info dicts, one per env (the reset info for first steps when known).

        Returns:
            Arrays (n_envs, *shape) by field name; missing fields get their default.
        """
        return {}

    def features(self) -> dict[str, int]:
        """Actor-critic features this term provides: name -> size."""
        return {}

    def feature(self, name: str, state: State) -> torch.Tensor:
        """Compute feature ``name`` from RSSM states (any leading shape)."""
        raise KeyError(f"{type(self).__name__} provides no feature {name!r}")

    def forward(self, ctx: PosteriorContext) -> TermOutput:
        """Losses and metrics from one update's posterior: ``forward(ctx) -> TermOutput``."""
        return TermOutput()


def action_dim(space: spaces.Space) -> int:
    """Size of the action vector the model consumes (one-hot for Discrete)."""
    if isinstance(space, spaces.Discrete):
        return int(space.n)
    if isinstance(space, spaces.Box) and len(space.shape) == 1:
        return int(space.shape[0])
    raise TypeError(f"DreamerV3 supports Discrete and 1-D Box action spaces, got {space}")


def observation_keys(space: spaces.Space) -> tuple[str, ...]:
    """The keys of an observation space: a Dict's keys in order, ``("obs",)`` for any other space."""
    return tuple(space.spaces) if isinstance(space, spaces.Dict) else ("obs",)


def select_keys(
    pattern: str, keys: Sequence[str], option: str, among: str = "the observation keys", note: str = ""
) -> tuple[str, ...]:
    """The ``keys`` that ``re.fullmatch`` matches with ``pattern``, in their order.

    Args:
        pattern: The regex (``DreamerConfig.encoder_keys`` or ``decoder_keys``).
        keys: The keys to choose from.
        option: The config field's name (for the error message).
        among: What ``keys`` are, for the error message (e.g. ``"the encoder's keys"``).
        note: Text the error message adds after the keys.

    Raises:
        ValueError: One line naming the value and the keys, if ``pattern`` is not a regex or
            matches none of ``keys``.
    """
    what = f"DreamerConfig.{option}={pattern!r}"
    examples = [keys[0], "|".join(keys[:2])] if len(keys) > 1 else [keys[0]]
    fix = "give a regex that re.fullmatch matches against one or more of them, e.g. "
    fix += ", ".join(map(repr, examples)) + ","
    try:
        regex = re.compile(pattern)
    except (re.error, TypeError) as err:
        raise ValueError(
            f"{what} is not a regular expression ({err}); {among} are {list(keys)}{note}: {fix} "
            "or '.*' for all"
        ) from None
    chosen = tuple(k for k in keys if regex.fullmatch(k))
    if not chosen:
        raise ValueError(
            f"{what} matches none of {among} {list(keys)}{note}; {fix} or '.*' for all"
        )
    return chosen


@dataclass(frozen=True)
class ObsLayout:
    """Which observation keys are images (CNN) and which vectors (MLP).

    Attributes:
        image_keys: Keys of uint8 images (rank 3).
        vector_keys: Keys of vector observations (flattened).
        channel_first: Per image key, whether the space is (C, H, W) (e.g. after SB3's
            ``VecTransposeImage``) or (H, W, C).
        image_shape: Combined (C, H, W) of the stacked image keys.
        vector_dims: Flattened size per vector key.
        is_dict: Whether the space is a Dict (otherwise the single key is ``"obs"``).
    """

    image_keys: tuple[str, ...]
    vector_keys: tuple[str, ...]
    channel_first: tuple[bool, ...]
    image_shape: tuple[int, int, int] | None
    vector_dims: tuple[int, ...]
    is_dict: bool

    @property
    def keys(self) -> tuple[str, ...]:
        """The image keys, then the vector keys."""
        return self.image_keys + self.vector_keys

    @staticmethod
    def from_space(space: spaces.Space, keys: Sequence[str] | None = None) -> ObsLayout:
        """Derive the layout from an observation space (Box or Dict of Box).

        Args:
            space: The observation space.
            keys: The keys to lay out (see :func:`select_keys`), in any order; None = all.
        """
        every = observation_keys(space)
        subs = dict(space.spaces) if isinstance(space, spaces.Dict) else {"obs": space}
        unknown = [k for k in keys or () if k not in subs]
        if unknown:
            raise KeyError(f"Observation keys {unknown} are not in the space's keys {list(every)}")
        items = [(k, subs[k]) for k in every if keys is None or k in keys]
        img, vec, cf, vdims, chans, hw = [], [], [], [], 0, None
        for key, sub in items:
            if not isinstance(sub, spaces.Box):
                raise TypeError(
                    f"Observation {key!r}: DreamerV3 supports Box (and Dict of Box) spaces, got {sub}"
                )
            if sub.dtype == np.uint8 and len(sub.shape) == 3:
                first = is_image_space_channels_first(sub)
                c, h, w = sub.shape if first else (sub.shape[2], sub.shape[0], sub.shape[1])
                if hw is not None and hw != (h, w):
                    raise ValueError(
                        f"All image observations must have the same size; {key!r} is {h}x{w}, not {hw}"
                    )
                img.append(key)
                cf.append(first)
                chans += c
                hw = (h, w)
            else:
                vec.append(key)
                vdims.append(int(np.prod(sub.shape)))
        shape = None if hw is None else (chans, hw[0], hw[1])
        return ObsLayout(
            tuple(img), tuple(vec), tuple(cf), shape, tuple(vdims), isinstance(space, spaces.Dict)
        )

    @staticmethod
    def for_model(space: spaces.Space, cfg: DreamerConfig) -> tuple[ObsLayout, ObsLayout]:
        """The encoder's and the decoder's layouts that ``cfg.encoder_keys`` / ``decoder_keys`` select.

        The decoder's keys are chosen among the encoder's.

        Raises:
            ValueError: If a pattern is not a regex or matches no key (one line, see
                :func:`select_keys`).
        """
        enc = select_keys(cfg.encoder_keys, observation_keys(space), "encoder_keys")
        note = f" (encoder_keys={cfg.encoder_keys!r}; the decoder reconstructs encoder keys only)"
        dec = select_keys(cfg.decoder_keys, enc, "decoder_keys", "the encoder's keys", note)
        return ObsLayout.from_space(space, enc), ObsLayout.from_space(space, dec)


class WorldModel(nn.Module):
    """Encoder, RSSM, decoder, reward and continue heads, plus registered loss terms.

    Args:
        obs_space: Observation space (as the agent's VecEnv returns it).
        act_space: Action space.
        cfg: Configuration.
        terms: Loss terms to own and train with the model optimiser.
    """

    def __init__(
        self,
        obs_space: spaces.Space,
        act_space: spaces.Space,
        cfg: DreamerConfig,
        terms: Sequence[LossTerm] = (),
    ) -> None:
        super().__init__()
        self.cfg = cfg
        # the keys the encoder consumes and the decoder reconstructs (DreamerConfig.encoder_keys /
        # decoder_keys); the replay stores every key of the space either way
        self.layout, self.dec_layout = ObsLayout.for_model(obs_space, cfg)
        self.act_dim = action_dim(act_space)
        self.twohot = TwoHot(cfg.bins)
        lay, dec = self.layout, self.dec_layout
        embed = 0
        if lay.image_shape is not None:
            c, h, w = lay.image_shape
            self.cnn = ConvEncoder(c, (h, w), cfg.cnn_depth, cfg.cnn_minres)
            embed += self.cnn.out_dim
        else:
            self.cnn = None
        vdim = sum(lay.vector_dims)
        if vdim:
            self.mlp_enc = MLP(vdim, None, cfg.mlp_layers, cfg.units)
            embed += self.mlp_enc.out_dim
        else:
            self.mlp_enc = None
        self.embed_dim = embed
        self.rssm = RSSM(embed, self.act_dim, cfg.deter, cfg.hidden, cfg.stoch, cfg.classes, cfg.unimix)
        feat = self.rssm.feat_dim
        self.cnn_dec = (
            ConvDecoder(feat, dec.image_shape[0], dec.image_shape[1:], cfg.cnn_depth, cfg.cnn_minres)
            if dec.image_shape is not None
            else None
        )
        if cfg.channels_last and self.cnn is not None:
            self.cnn.to(memory_format=torch.channels_last)
        if cfg.channels_last and self.cnn_dec is not None:
            self.cnn_dec.to(memory_format=torch.channels_last)
            self.cnn_dec.channels_last = True
        dec_vdim = sum(dec.vector_dims)
        self.mlp_dec = MLP(feat, dec_vdim, cfg.mlp_layers, cfg.units) if dec_vdim else None
        self.reward_head = MLP(feat, cfg.bins, cfg.head_layers, cfg.units, zero_out=True)
        self.cont_head = MLP(feat, 1, cfg.head_layers, cfg.units)
        self.terms = nn.ModuleDict()
        for term in terms:
            if term.name in self.terms:
                raise ValueError(f"Two loss terms are named {term.name!r}; names must be unique")
            self.terms[term.name] = term
        self._feature_owner: dict[str, tuple[LossTerm | None, int]] = {"f": (None, feat)}
        for term in terms:
            for name, dim in term.features().items():
                if name in self._feature_owner:
                    raise ValueError(f"Feature {name!r} is provided twice")
                self._feature_owner[name] = (term, dim)
        if cfg.ac_input not in self._feature_owner:
            raise ValueError(
                f"ac_input={cfg.ac_input!r} is not provided; available: {', '.join(self._feature_owner)}"
            )

    # ----- features -----
    @property
    def ac_feature_dim(self) -> int:
        """Size of the feature the actor and critic consume."""
        return self._feature_owner[self.cfg.ac_input][1]

    def ac_feature(self, state: State) -> torch.Tensor:
        """The actor-critic input selected by ``cfg.ac_input`` ("f" = concat(d_t, z_t))."""
        owner, _ = self._feature_owner[self.cfg.ac_input]
        return state.feat() if owner is None else owner.feature(self.cfg.ac_input, state)

    def replay_fields(self) -> dict[str, FieldSpec]:
        """Extra replay fields of all loss terms."""
        out: dict[str, FieldSpec] = {}
        for term in self.terms.values():
            for k, v in term.replay_fields().items():
                if k in out:
                    raise ValueError(f"Replay field {k!r} is registered twice")
                out[k] = v
        return out

    # ----- encoder / decoder -----
    def images(self, batch: dict[str, torch.Tensor], layout: ObsLayout | None = None) -> torch.Tensor | None:
        """Stack the image keys channel-first as float in [0, 1]: (B, T, C, H, W).

        Args:
            batch: Tensors keyed ``obs/<key>`` (other keys are ignored).
            layout: Whose image keys: the encoder's (None) or ``self.dec_layout``.
        """
        lay = self.layout if layout is None else layout
        if lay.image_shape is None:
            return None
        parts = []
        for key, first in zip(lay.image_keys, lay.channel_first, strict=True):
            x = batch[f"obs/{key}"]
            if not first:
                x = x.permute(0, 1, 4, 2, 3)
            parts.append(x)
        # contiguous while still uint8 (a quarter of the bytes), then one conversion pass
        x = parts[0].contiguous() if len(parts) == 1 else torch.cat(parts, 2)
        return x.float().div_(255.0)

    def vectors(self, batch: dict[str, torch.Tensor], layout: ObsLayout | None = None) -> torch.Tensor | None:
        """Concatenate the vector keys as float: (B, T, D).

        Args:
            batch: Tensors keyed ``obs/<key>`` (other keys are ignored).
            layout: Whose vector keys: the encoder's (None) or ``self.dec_layout``.
        """
        lay = self.layout if layout is None else layout
        if not lay.vector_keys:
            return None
        parts = [batch[f"obs/{k}"].float().flatten(2) for k in lay.vector_keys]
        return parts[0] if len(parts) == 1 else torch.cat(parts, -1)

    def encode(self, images: torch.Tensor | None, vectors: torch.Tensor | None) -> torch.Tensor:
        """Embed (B, T, ...) observations, batched over time: (B, T, E)."""
        return self._encode_centred(None if images is None else images - 0.5, vectors)

    def _encode_centred(self, centred: torch.Tensor | None, vectors: torch.Tensor | None) -> torch.Tensor:
        """:meth:`encode` of images already shifted to [-0.5, 0.5]."""
        outs = []
        if centred is not None:
            B, T = centred.shape[:2]
            x = centred.reshape(B * T, *centred.shape[2:])
            if self.cfg.channels_last:
                x = x.contiguous(memory_format=torch.channels_last)
            outs.append(self.cnn(x).reshape(B, T, -1))
        if vectors is not None:
            outs.append(self.mlp_enc(symlog(vectors)))
        return outs[0] if len(outs) == 1 else torch.cat(outs, -1)

    # ----- training -----
    def loss(
        self, batch: dict[str, torch.Tensor], progress: float = 0.0, generator: torch.Generator | None = None
    ) -> tuple[torch.Tensor, State, dict[str, Any]]:
        """The world-model loss of one replay batch.

        Args:
            batch: Replay batch on the device (see :class:`PosteriorContext`); images uint8.
            progress: Training progress in [0, 1], passed to the loss terms.
            generator: Random generator for the augmentation.

        Returns:
            Scalar loss, the posterior states (B, T, ...) and metrics.
        """
        cfg = self.cfg
        is_first = batch["is_first"]
        action = batch["action"]
        prev_action = torch.cat([torch.zeros_like(action[:, :1]), action[:, :-1]], 1)
        prev_action = prev_action * (~is_first)[..., None].to(action.dtype)
        images = self.images(batch)
        vectors = self.vectors(batch)
        # pixels in [-0.5, 0.5]: the encoder input unless augmented, and the reconstruction target
        # when the decoder reconstructs the encoder's image keys (else those decoder_keys select)
        enc_input = None if images is None else images - 0.5
        lay, dec_lay = self.layout, self.dec_layout
        if dec_lay.image_keys == lay.image_keys:
            target = enc_input
        else:
            dec_images = self.images(batch, dec_lay)
            target = None if dec_images is None else dec_images - 0.5
        dec_vectors = vectors if dec_lay.vector_keys == lay.vector_keys else self.vectors(batch, dec_lay)
        if images is not None and cfg.augment:
            enc_input = (
                augment_images(
                    images,
                    cfg.aug_brightness,
                    cfg.aug_contrast,
                    cfg.aug_gamma,
                    cfg.aug_blur_prob,
                    cfg.aug_noise_std,
                    generator,
                )
                - 0.5
            )
        embed = self._encode_centred(enc_input, vectors)
        post, prior_logits = self.rssm.observe(embed, prev_action, is_first)
        feat = post.feat()
        losses: dict[str, torch.Tensor] = {}
        dyn, rep, kl = self.rssm.kl_losses(post.logits, prior_logits, cfg.free_bits)
        losses["dyn"] = dyn.mean()
        losses["rep"] = rep.mean()
        B, T = is_first.shape
        flat = feat.reshape(B * T, -1)
        dec = torch.zeros((), device=feat.device)
        if self.cnn_dec is not None:
            pred = self.cnn_dec(flat).float().reshape(B, T, *target.shape[2:])
            # summed squared error per frame, averaged over frames (one fused pass over the pixels)
            dec = dec + F.mse_loss(pred, target, reduction="sum") / (B * T)
        if self.mlp_dec is not None:
            pred = self.mlp_dec(feat).float()
            dec = dec + ((pred - symlog(dec_vectors)) ** 2).sum(-1).mean()
        losses["dec"] = dec
        rew_logits = self.reward_head(feat)
        losses["reward"] = -self.twohot.log_prob(rew_logits, batch["reward"]).mean()
        cont_target = 1.0 - batch["is_terminal"].float()
        cont_logits = self.cont_head(feat).squeeze(-1).float()
        losses["cont"] = F.binary_cross_entropy_with_logits(cont_logits, cont_target)
        total = (
            cfg.dyn_scale * losses["dyn"]
            + cfg.rep_scale * losses["rep"]
            + cfg.dec_scale * losses["dec"]
            + cfg.reward_loss_scale * losses["reward"]
            + cfg.cont_scale * losses["cont"]
        )
        metrics: dict[str, Any] = {f"loss_{k}": v.detach() for k, v in losses.items()}
        metrics["kl"] = kl.mean()
        metrics["post_entropy"] = -(post.logits.exp() * post.logits).sum((-2, -1)).mean().detach()
        if self.terms:
            ctx = PosteriorContext(
                post, prior_logits, embed, feat, batch, is_first, prev_action, progress, self
            )
            for name, term in self.terms.items():
                out = term(ctx)
                for k, v in out.losses.items():
                    total = total + v
                    metrics[f"{name}/loss_{k}"] = v.detach()
                for k, v in out.metrics.items():
                    metrics[f"{name}/{k}"] = v.detach() if torch.is_tensor(v) else v
        metrics["loss_model"] = total.detach()
        return total, post, metrics

    def reward(self, feat: torch.Tensor) -> torch.Tensor:
        """Predicted reward (original scale) from model features."""
        return self.twohot.mean(self.reward_head(feat))

    def cont(self, feat: torch.Tensor) -> torch.Tensor:
        """Predicted continuation probability from model features."""
        return torch.sigmoid(self.cont_head(feat).squeeze(-1))
