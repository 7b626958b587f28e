"""Configuration of the DreamerV3 learner: one frozen dataclass, named sizes, and a strict builder.

The defaults are the 2023 DreamerV3 recipe as the paper's protocol table states it (Hafner et al.,
"Mastering Diverse Domains through World Models"), at the paper's size; the other sizes of
:data:`SIZES` change only the network sizes and, for ``debug``, the replay batch so that a CPU can
train in minutes. A config with no size named has the paper's (:data:`DEFAULT_SIZE`), whether it
is built by the dataclass, :func:`make_config` or an agent.

Build a configuration with :func:`make_config`, which starts from the dataclass defaults, applies
one size, then the overrides, and rejects any key the dataclass does not have::

    cfg = make_config("small", deter=768, augment=True)

Subclasses of :class:`DreamerConfig` (the paper's auxiliaries add fields:
:class:`~dreamer_plugin.auxiliary.config.AuxConfig`) work with the same builder:
``make_config("debug", config_class=MyConfig, lambda_sem=0.3)``.

The process's CPU thread count is not a setting of the learner: the caller sets it
(``torch.set_num_threads``; the CLI's run key ``torch_threads``).
"""

from __future__ import annotations

import dataclasses
import difflib
import re
from dataclasses import dataclass, fields
from typing import Any, TypeVar

__all__ = ["DreamerConfig", "SIZES", "DEFAULT_SIZE", "make_config", "config_to_dict", "config_from_dict"]


@dataclass(frozen=True)
class DreamerConfig:
    """All settings of the DreamerV3 learner.

    Sizes:
        deter: Size of the GRU's deterministic state d_t.
        hidden: Hidden units of the RSSM's input and output layers.
        stoch: Number of categorical variables in z_t.
        classes: Classes per categorical variable in z_t.
        units: Hidden units of the MLP encoder, decoder and heads.
        mlp_layers: Layers of the vector encoder and decoder MLPs.
        head_layers: Layers of the reward, continue, actor and critic MLPs.
        cnn_depth: Channels of the first CNN stage (doubled per stage).
        cnn_minres: Spatial size (pixels) where the CNN encoder stops halving.
        unimix: Uniform mixture of the categorical latents and the discrete actor (0.01 = 1%).
        bins: Bins of the two-hot symexp reward and value distributions.

    World model loss:
        free_bits: KL free bits (nats, per time step, summed over the latent).
        dyn_scale: Weight of the dynamics KL, KL(sg(post) || prior).
        rep_scale: Weight of the representation KL, KL(post || sg(prior)).
        dec_scale: Weight of the reconstruction loss.
        reward_loss_scale: Weight of the reward head loss (not the env reward's scale: that is
            the CLI's run key ``reward_scale``).
        cont_scale: Weight of the continue head loss.

    Behaviour:
        imag_horizon: Imagination horizon (steps) from every replayed posterior state.
        discount: Per-step discount, folded into the predicted continuation (0.997 = 1 - 1/333).
        return_lambda: Lambda of the lambda-returns.
        return_bootstrap: Which critic the lambda-returns bootstrap from (and the actor's baseline
            is): "critic" (the live critic, DreamerV3 2023, whose slow critic only regularises) or
            "slow" (the slowly updated target critic V^-, as the paper writes the return; the
            ``paper`` size and every size of the variants of :mod:`dreamer_plugin.variants`).
        actor_entropy: Entropy bonus coefficient of the actor.
        retnorm_decay: EMA decay of the 5th/95th return percentiles.
        retnorm_low: Lower percentile (in percent) of the return normaliser.
        retnorm_high: Upper percentile (in percent) of the return normaliser.
        retnorm_max: The normaliser divides by max(retnorm_max, high - low).
        slow_critic_fraction: EMA mixing fraction of the slow critic per update.
        slow_critic_every: Update the slow critic every this many critic updates.
        slowreg_scale: Weight of the critic's regulariser toward the slow critic's prediction.
        actor_grad_discrete: Actor gradient for Discrete actions: "reinforce" or "backprop".
        actor_grad_continuous: Actor gradient for Box actions: "backprop" or "reinforce".
        actor_min_std: Minimum std of the bounded normal actor (actions in [-1, 1]).
        actor_max_std: Maximum std of the bounded normal actor.
        ac_input: Name of the feature the actor and critic consume ("f" = concat(d_t, z_t); loss
            terms can register more, e.g. a semantic projection).

    Optimisers (Adam):
        model_lr, model_eps, model_clip: World model learning rate, epsilon, global grad-norm clip.
        actor_lr, actor_eps, actor_clip: Actor learning rate, epsilon, grad-norm clip.
        critic_lr, critic_eps, critic_clip: Critic learning rate, epsilon, grad-norm clip.

    Replay and schedule:
        batch_size: Sequences per training batch.
        batch_length: Steps per sequence.
        replay_capacity: Transitions kept in replay (shared over the vectorised envs).
        train_ratio: Replayed steps per environment step (updates = env_steps * ratio / (B * T)).
        prefill: Environment steps collected with random actions before the first update.
        prefill_hold: Env steps each random prefill action is held for (1 = a fresh uniform
            action every step, DreamerV3's prefill). Holding draws temporally correlated
            exploration: on town_gym's 147 actions, uniform per-step actions average zero
            throttle and the car crawls (1.0 km/h mean over 6,000 steps), while actions held for
            20 steps (1 s) reach 7.8 km/h with 30 % of the steps above 3 m/s and episodes that
            end off the road (``examples/prefill_speeds.py``; docs/dreamer.md, "Camera driving
            check").
        explore_prob: After prefill, the probability per env step (per env) that a uniform
            random action starts and is held for ``explore_hold`` steps instead of the actor's
            sample (0 = DreamerV3, which explores only through the actor's entropy). Training
            only: ``predict`` and validation never explore. Held random actions, as the held
            prefill's, keep actions other than the committed actor's in the replay, so that the
            world model can learn what they do (docs/dreamer.md, "Camera driving check", items 10
            and 11: at 0.05 on the camera it did not within 25,000 steps). DreamerV1 and V2
            explored with per-step action noise (Gaussian, or epsilon-greedy for discrete actions).
        explore_hold: Env steps each exploration action is held for.

    Observation keys (regexes matched with ``re.fullmatch`` against the observation keys: a Dict
    space's keys, or ``"obs"`` for any other space; DreamerV3's ``enc.spaces`` / ``dec.spaces``):
        encoder_keys: Keys the world model's encoder consumes (``".*"`` = all). Keys it leaves
            out are still stored in replay as ``obs/<key>`` for loss terms to read, e.g. the camera
            frame of the semantic variants' OpenCLIP targets beside a state-only world model
            (``encoder_keys="state"`` on town_gym's ``observation="dict"``).
        decoder_keys: Keys the decoder reconstructs, matched against the encoder's keys only
            (``".*"`` = every encoded key): each reconstruction target is also an input, as in the
            paper's world model; reconstructing a key the model never sees would be privileged
            supervision, which no variant uses.

    Augmentation (encoder input only; the paper's Dreamer-Aug):
        augment: Switch the image augmentation on.
        aug_brightness: Brightness factor range, multiplied by U(1 - x, 1 + x).
        aug_contrast: Contrast factor range around the per-image mean.
        aug_gamma: Gamma exponent range U(1 - x, 1 + x).
        aug_blur_prob: Probability of a 3 x 3 Gaussian blur per sequence.
        aug_noise_std: Std of additive Gaussian pixel noise (pixels scaled to [0, 1]).

    Runtime:
        log_every: Record training metrics every this many gradient updates.
        precision: Arithmetic of the update's forward passes: "float32" (the reference) or
            "bfloat16" (``torch.autocast``: matrix products and convolutions in bf16, parameters,
            optimiser states, distributions and losses in float32; for GPUs with bf16 units).
        channels_last: Keep image tensors and the CNN encoder/decoder in channels-last memory
            layout (faster convolutions on GPUs, especially with bf16).
        compile_rssm: ``torch.compile`` the deterministic cores of the RSSM's observe and
            imagination loops (compiles once per shape; for GPUs, where a step is many small
            kernels).
    """

    # sizes
    deter: int = 4096
    hidden: int = 1024
    stoch: int = 32
    classes: int = 32
    units: int = 1024
    mlp_layers: int = 5
    head_layers: int = 5
    cnn_depth: int = 96
    cnn_minres: int = 4
    unimix: float = 0.01
    bins: int = 255
    # world model loss
    free_bits: float = 1.0
    dyn_scale: float = 0.5
    rep_scale: float = 0.1
    dec_scale: float = 1.0
    reward_loss_scale: float = 1.0
    cont_scale: float = 1.0
    # behaviour
    imag_horizon: int = 15
    discount: float = 0.997
    return_lambda: float = 0.95
    return_bootstrap: str = "critic"
    actor_entropy: float = 3e-4
    retnorm_decay: float = 0.99
    retnorm_low: float = 5.0
    retnorm_high: float = 95.0
    retnorm_max: float = 1.0
    slow_critic_fraction: float = 0.02
    slow_critic_every: int = 1
    slowreg_scale: float = 1.0
    actor_grad_discrete: str = "reinforce"
    actor_grad_continuous: str = "backprop"
    actor_min_std: float = 0.1
    actor_max_std: float = 1.0
    ac_input: str = "f"
    # optimisers
    model_lr: float = 1e-4
    model_eps: float = 1e-8
    model_clip: float = 1000.0
    actor_lr: float = 3e-5
    actor_eps: float = 1e-5
    actor_clip: float = 100.0
    critic_lr: float = 3e-5
    critic_eps: float = 1e-5
    critic_clip: float = 100.0
    # replay and schedule
    batch_size: int = 16
    batch_length: int = 64
    replay_capacity: int = 100_000
    train_ratio: float = 512.0
    prefill: int = 1024
    prefill_hold: int = 1
    explore_prob: float = 0.0
    explore_hold: int = 5
    # augmentation
    augment: bool = False
    aug_brightness: float = 0.2
    aug_contrast: float = 0.2
    aug_gamma: float = 0.2
    aug_blur_prob: float = 0.2
    aug_noise_std: float = 0.01
    # observation keys
    encoder_keys: str = ".*"
    decoder_keys: str = ".*"
    # runtime
    log_every: int = 100
    precision: str = "float32"
    channels_last: bool = False
    compile_rssm: bool = False

    def __post_init__(self) -> None:
        positive = (
            "deter",
            "hidden",
            "stoch",
            "classes",
            "units",
            "cnn_depth",
            "bins",
            "imag_horizon",
            "batch_size",
            "batch_length",
            "replay_capacity",
            "slow_critic_every",
            "log_every",
        )
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"DreamerConfig.{name} must be > 0, got {getattr(self, name)}")
        if self.bins % 2 == 0:
            raise ValueError(f"DreamerConfig.bins must be odd so that 0 is a bin centre, got {self.bins}")
        for name in ("actor_grad_discrete", "actor_grad_continuous"):
            if getattr(self, name) not in ("reinforce", "backprop"):
                raise ValueError(
                    f"DreamerConfig.{name} must be 'reinforce' or 'backprop', got {getattr(self, name)!r}"
                )
        if self.return_bootstrap not in ("critic", "slow"):
            raise ValueError(
                f"DreamerConfig.return_bootstrap must be 'critic' or 'slow', got {self.return_bootstrap!r}"
            )
        if self.precision not in ("float32", "bfloat16"):
            raise ValueError(
                f"DreamerConfig.precision must be 'float32' or 'bfloat16', got {self.precision!r}"
            )
        if not 0.0 <= self.unimix < 1.0:
            raise ValueError(f"DreamerConfig.unimix must be in [0, 1), got {self.unimix}")
        if not 0.0 < self.discount <= 1.0 or not 0.0 <= self.return_lambda <= 1.0:
            raise ValueError("DreamerConfig.discount must be in (0, 1] and return_lambda in [0, 1]")
        if self.replay_capacity < self.batch_length:
            raise ValueError("DreamerConfig.replay_capacity must be at least batch_length")
        if self.train_ratio < 0 or self.prefill < 0:
            raise ValueError("DreamerConfig.train_ratio and prefill must be >= 0")
        if not isinstance(self.prefill_hold, int) or self.prefill_hold < 1:
            raise ValueError(f"DreamerConfig.prefill_hold must be an integer >= 1, got {self.prefill_hold!r}")
        if not isinstance(self.explore_hold, int) or self.explore_hold < 1:
            raise ValueError(f"DreamerConfig.explore_hold must be an integer >= 1, got {self.explore_hold!r}")
        if (
            not isinstance(self.explore_prob, (int, float))
            or isinstance(self.explore_prob, bool)
            or not 0.0 <= self.explore_prob <= 1.0
        ):
            raise ValueError(f"DreamerConfig.explore_prob must be in [0, 1], got {self.explore_prob!r}")
        for name in ("encoder_keys", "decoder_keys"):
            value = getattr(self, name)
            try:
                re.compile(value)
            except (re.error, TypeError) as err:
                raise ValueError(
                    f"DreamerConfig.{name}={value!r} is not a regular expression ({err}); give a Python "
                    "regex that re.fullmatch matches against the observation keys (a Dict space's keys, "
                    "'obs' for any other space), e.g. 'state' or 'camera|state', or '.*' for all"
                ) from None


#: The fields a size sets (``paper``: the dataclass's defaults).
_SIZE_FIELDS = ("deter", "hidden", "stoch", "classes", "units", "mlp_layers", "head_layers", "cnn_depth")

#: The size of a config that names none: the paper's, the dataclass's own sizes.
DEFAULT_SIZE = "paper"

#: The learner's sizes (ordered small to large). Only sizes and, for ``debug``, the batch length and
#: the critic's learning rate differ from the DreamerV3 recipe; every other learning rate and loss
#: setting stays the recipe's, and ``paper`` also bootstraps the returns from the slow critic as the
#: paper does.
SIZES: dict[str, dict[str, Any]] = {
    # CPU size: trains CartPole on one core (shorter chunks: 16 x 32 steps per batch). Its critic
    # learns 10x faster than the recipe's 3e-5: a CPU run makes a few thousand updates, and at 3e-5
    # the critic (zero-initialised two-hot head) stays far below its lambda-return targets (CartPole,
    # 434 updates: value 0.06 against returns of 3.6), which makes the REINFORCE advantages
    # ret - V a large action-independent offset, i.e. noise. It keeps the recipe's train_ratio 512:
    # at 128 CartPole was not solved in 20K env steps, at 512 in 8K (docs/dreamer.md).
    "debug": dict(
        critic_lr=3e-4,
        deter=128,
        hidden=128,
        stoch=16,
        classes=16,
        units=128,
        mlp_layers=2,
        head_layers=2,
        cnn_depth=16,
        batch_size=16,
        batch_length=32,
    ),
    # about DreamerV3's 12M size
    "small": dict(
        deter=1024, hidden=512, stoch=32, classes=32, units=512, mlp_layers=3, head_layers=3, cnn_depth=32
    ),
    # about DreamerV3's 50M size
    "medium": dict(
        deter=2048, hidden=640, stoch=32, classes=32, units=640, mlp_layers=4, head_layers=4, cnn_depth=48
    ),
    # about DreamerV3's 100M size
    "large": dict(
        deter=3072, hidden=768, stoch=32, classes=32, units=768, mlp_layers=4, head_layers=4, cnn_depth=64
    ),
    # the paper's protocol table, the dataclass's defaults: deter 4096, hidden 1024, stoch 32 x 32;
    # the paper's lambda-return bootstraps from the slow target critic V^-
    "paper": {
        **{name: DreamerConfig.__dataclass_fields__[name].default for name in _SIZE_FIELDS},
        "return_bootstrap": "slow",
    },
}

C = TypeVar("C", bound=DreamerConfig)


#: Keys that earlier versions took, and what replaced them (named in the unknown-key error).
_RENAMED = {
    "preset": "renamed 'size'",
    "reward_scale": "renamed 'reward_loss_scale'",
    "torch_threads": "removed: the caller sets torch.set_num_threads (the CLI's run key torch_threads)",
}


def _check_keys(cls: type, keys: Any, where: str) -> None:
    valid = [f.name for f in fields(cls)]
    unknown = [k for k in keys if k not in valid]
    if unknown:
        hints = []
        for k in unknown:
            close = difflib.get_close_matches(k, valid, n=1)
            if k in _RENAMED:
                hints.append(f"{k!r} ({_RENAMED[k]})")
            else:
                hints.append(f"{k!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
        raise TypeError(
            f"Unknown {cls.__name__} key(s) in {where}: {', '.join(hints)}. Valid keys: {', '.join(valid)}"
        )


def make_config(
    size: str = DEFAULT_SIZE,
    config_class: type[C] = DreamerConfig,
    sizes: dict | None = None,
    **overrides: Any,
) -> C:
    """Build a configuration from a size plus overrides.

    Args:
        size: The size, one of ``SIZES`` (``debug``, ``small``, ``medium``, ``large``, ``paper``),
            or of ``sizes`` when given.
        config_class: The dataclass to build (a subclass of :class:`DreamerConfig` for extensions).
        sizes: Size table to use instead of ``SIZES`` (the variants fold their switches into it).
        **overrides: Field values that replace the size's.

    Returns:
        The frozen configuration.

    Raises:
        ValueError: If the size is unknown.
        TypeError: If an override names a field the dataclass does not have (the message lists the
            valid keys).
    """
    table = SIZES if sizes is None else sizes
    if size not in table:
        raise ValueError(f"Unknown size {size!r}; choose one of: {', '.join(table)}")
    _check_keys(config_class, table[size], f"size {size!r}")
    _check_keys(config_class, overrides, "overrides")
    return config_class(**{**table[size], **overrides})


def config_to_dict(cfg: DreamerConfig) -> dict[str, Any]:
    """Return the configuration as a plain JSON-serialisable dict (with its class name)."""
    return {"config_class": type(cfg).__name__, **dataclasses.asdict(cfg)}


def config_from_dict(data: dict[str, Any], config_class: type[C] = DreamerConfig) -> C:
    """Rebuild a configuration saved by :func:`config_to_dict`, rejecting unknown keys."""
    data = {k: v for k, v in data.items() if k != "config_class"}
    _check_keys(config_class, data, "saved config")
    return config_class(**data)

