"""Town labels, the town adversary ``D_adv(GRL_gamma(x))``, and the predictability probe.

Town labels are the source-town identity, ``0`` for Town05 and ``1`` for Town06, as
``town_gym`` reports them in ``info["domain_label"]`` (``-1`` for the held-out Town03 and
Town04). Held-out towns never enter a town loss: :func:`domain_label_from_info` raises
:class:`HeldOutTownError` when a training step comes from one, and :func:`check_domain_labels`
rejects any masked label outside the source label set.

The probe is the paper's source-training diagnostic ("source-town predictability of the feature
used by the domain head"): a logistic regression trained on the *detached* feature, with its own
Adam state kept in buffers, so it never changes the agent. Each update it is first scored on the
new batch (before it learns from it) and reports its accuracy and its *predictability gain*
``H(prior) - CE(probe)`` in nats, where ``H(prior)`` is the entropy of the batch's label
frequencies: about 0 when the feature carries no more town information than the label frequency
itself, up to ``log 2 = 0.69`` when the town is perfectly predictable.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import torch
import torch.nn.functional as F
from torch import nn

from town_gym.towns import DOMAIN_LABELS, HeldOutTownError  # the town split's one owner

from .grl import grad_reverse
from .heads import TownClassifier

__all__ = [
    "DOMAIN_LABELS",
    "HeldOutTownError",
    "domain_label_from_info",
    "check_domain_labels",
    "masked_cross_entropy",
    "TownAdversary",
    "PredictabilityProbe",
]

def domain_label_from_info(info: Mapping) -> int:
    """The source-town label of one environment step.

    Args:
        info: The step's ``info`` dict; must hold ``"domain_label"`` (``town_gym`` sets it, with
            ``"town"``).

    Returns:
        ``0`` (Town05) or ``1`` (Town06).

    Raises:
        HeldOutTownError: If the step comes from a held-out town (label ``-1`` or ``None``) or
            the label is not a source label.
        KeyError: If the environment does not report ``domain_label``.
    """
    if "domain_label" not in info:
        raise KeyError("a town-supervised variant needs info['domain_label'] at every step (0 Town05, "
                       "1 Town06), as town_gym's source-town environments report it; this environment's info "
                       f"has only {sorted(info)}. Train town-supervised variants on "
                       "TownGym/SourceTowns-v0, or "
                       "pick a variant without town labels (dreamer_std, dreamer_aug, semsty_noloss, "
                       "sem_rollout_aux, policy_sem_noloss).")
    label = info["domain_label"]
    town = info.get("town", "?")
    if label is None or int(label) < 0:
        raise HeldOutTownError(
            f"town {town!r} is held out (domain_label={label!r}): held-out towns must never enter training "
            f"with town labels. Train on the source towns {sorted(DOMAIN_LABELS)} only "
            "(TownGym/SourceTowns-v0) and evaluate held-out towns without learning.")
    if int(label) not in DOMAIN_LABELS.values():
        raise HeldOutTownError(f"domain_label {label!r} of town {town!r} is not a source-town label "
                               f"{DOMAIN_LABELS}")
    return int(label)


def check_domain_labels(labels: torch.Tensor, mask: torch.Tensor, num_towns: int = 2) -> None:
    """Reject any labelled sample whose label is not a source town.

    Raises:
        HeldOutTownError: If a sample with ``mask`` set has a label outside ``[0, num_towns)``.
    """
    bad = mask.to(torch.bool) & ((labels < 0) | (labels >= num_towns))
    if bool(bad.any()):
        values = sorted({int(v) for v in labels[bad].flatten().tolist()})
        raise HeldOutTownError(f"town-loss samples carry non-source labels {values} (source labels are "
                               f"0..{num_towns - 1}: {DOMAIN_LABELS}); held-out towns never enter a town "
                               "loss")


def masked_cross_entropy(logits: torch.Tensor, labels: torch.Tensor, mask: torch.Tensor
                         ) -> tuple[torch.Tensor, torch.Tensor]:
    """Cross-entropy and accuracy over the samples with ``mask`` set.

    Args:
        logits: ``(..., K)``.
        labels: ``(...)`` integer labels (anything where ``mask`` is 0).
        mask: ``(...)`` 0/1 availability of the label.

    Returns:
        ``E[m CE] / E[m]`` (0 with a graph when no sample is labelled) and the accuracy (detached).
    """
    flat_logits = logits.reshape(-1, logits.shape[-1])
    flat_mask = mask.reshape(-1).to(flat_logits.dtype)
    safe = torch.where(flat_mask > 0, labels.reshape(-1).long(), torch.zeros((), dtype=torch.long,
                                                                              device=labels.device))
    ce = F.cross_entropy(flat_logits, safe, reduction="none")
    count = flat_mask.sum().clamp(min=1.0)
    loss = (ce * flat_mask).sum() / count
    acc = (((flat_logits.argmax(-1) == safe).to(flat_mask.dtype) * flat_mask).sum() / count).detach()
    return loss, acc


class TownAdversary(nn.Module):
    """``D_adv(GRL_gamma(x))`` with masked cross-entropy.

    Args:
        in_dim: Size of the feature it reads (``s_t`` or ``f_t``).
        hidden: Hidden units (the paper: 256).
        num_towns: Source towns (2).
    """

    def __init__(self, in_dim: int, hidden: int = 256, num_towns: int = 2):
        super().__init__()
        self.num_towns = num_towns
        self.head = TownClassifier(in_dim, hidden, num_towns)

    def forward(self, feature: torch.Tensor, labels: torch.Tensor, mask: torch.Tensor, gamma: float
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """Loss and accuracy; the gradient reaching ``feature`` is ``-gamma`` times the head's."""
        check_domain_labels(labels, mask, self.num_towns)
        return masked_cross_entropy(self.head(grad_reverse(feature, gamma)), labels, mask)


class PredictabilityProbe(nn.Module):
    """Logistic-regression probe of source-town predictability on a detached feature.

    Its weights and Adam moments are buffers: they are saved with the agent but are not
    parameters, so no optimiser of the agent ever touches them and the probe never changes the
    agent's gradients.

    Args:
        in_dim: Size of the probed feature.
        num_towns: Source towns (2).
        lr: Adam learning rate of the probe.
    """

    def __init__(self, in_dim: int, num_towns: int = 2, lr: float = 1e-2):
        super().__init__()
        self.num_towns, self.lr = num_towns, float(lr)
        self.register_buffer("weight", torch.zeros(in_dim, num_towns))
        self.register_buffer("bias", torch.zeros(num_towns))
        for name in ("m_w", "v_w"):
            self.register_buffer(name, torch.zeros(in_dim, num_towns))
        for name in ("m_b", "v_b"):
            self.register_buffer(name, torch.zeros(num_towns))
        self.register_buffer("steps", torch.zeros((), dtype=torch.long))

    @staticmethod
    def _standardise(x: torch.Tensor) -> torch.Tensor:
        return (x - x.mean(0)) / (x.std(0, unbiased=False) + 1e-5)

    @torch.no_grad()
    def update(self, feature: torch.Tensor, labels: torch.Tensor, mask: torch.Tensor
               ) -> dict[str, torch.Tensor]:
        """Score the probe on a batch, then take one Adam step on it.

        Args:
            feature: ``(..., D)`` probed feature (detached here).
            labels: ``(...)`` source-town labels.
            mask: ``(...)`` label availability.

        Returns:
            ``probe_acc`` (accuracy before the step) and ``probe_gain`` (nats, see the module
            docstring); empty when fewer than two labelled samples are in the batch.
        """
        keep = mask.reshape(-1).to(torch.bool)
        if int(keep.sum()) < 2:
            return {}
        x = self._standardise(feature.reshape(-1, feature.shape[-1]).detach().float()[keep])
        y = labels.reshape(-1)[keep].long()
        check_domain_labels(y, torch.ones_like(y), self.num_towns)
        freq = torch.bincount(y, minlength=self.num_towns).float() / len(y)
        prior_entropy = -(freq[freq > 0] * freq[freq > 0].log()).sum()
        with torch.enable_grad():
            w = self.weight.clone().requires_grad_(True)
            b = self.bias.clone().requires_grad_(True)
            logits = x @ w + b
            ce = F.cross_entropy(logits, y)
            gw, gb = torch.autograd.grad(ce, (w, b))
        acc = (logits.argmax(-1) == y).float().mean()
        self.steps += 1
        t = float(self.steps)
        beta1, beta2, eps = 0.9, 0.999, 1e-8
        for p, g, m, v in ((self.weight, gw, self.m_w, self.v_w), (self.bias, gb, self.m_b, self.v_b)):
            m.mul_(beta1).add_(g, alpha=1 - beta1)
            v.mul_(beta2).addcmul_(g, g, value=1 - beta2)
            step = self.lr * math.sqrt(1 - beta2 ** t) / (1 - beta1 ** t)
            p.sub_(step * m / (v.sqrt() + eps))
        return {"probe_acc": acc.detach(), "probe_gain": (prior_entropy - ce).detach()}
