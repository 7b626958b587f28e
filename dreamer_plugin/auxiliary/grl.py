"""Gradient reversal layer and the DANN schedule of its strength.

The town adversary of the paper is ``D_adv(GRL_gamma(x))``: the forward pass is the identity and
the backward pass multiplies the incoming gradient by ``-gamma``, so the domain head learns to
predict the source town while the feature that feeds it learns to hide it (Ganin and Lempitsky,
2015). ``gamma`` follows the DANN schedule ``gamma(p) = gamma_max * (2 / (1 + exp(-10 p)) - 1)``
with ``p`` the normalised training progress.
"""

from __future__ import annotations

import math

import torch

__all__ = ["GradientReversal", "grad_reverse", "dann_gamma"]


class GradientReversal(torch.autograd.Function):
    """Identity forward, ``-gamma * grad`` backward.

    Use through :func:`grad_reverse`; ``gamma`` is a Python float and receives no gradient.
    """

    @staticmethod
    def forward(ctx, x: torch.Tensor, gamma: float) -> torch.Tensor:  # noqa: D102
        ctx.gamma = float(gamma)
        return x.view_as(x)

    @staticmethod
    def backward(ctx, grad_output: torch.Tensor) -> tuple[torch.Tensor, None]:  # noqa: D102
        return -ctx.gamma * grad_output, None


def grad_reverse(x: torch.Tensor, gamma: float) -> torch.Tensor:
    """Apply the gradient reversal layer ``GRL_gamma``.

    Args:
        x: Any tensor.
        gamma: Reversal strength, ``>= 0``. ``0`` blocks the gradient to ``x`` entirely while the
            head behind the layer still learns.

    Returns:
        ``x`` unchanged in the forward pass; its gradient is ``-gamma`` times the incoming one.

    Raises:
        ValueError: If ``gamma`` is negative or not finite.
    """
    if not math.isfinite(gamma) or gamma < 0.0:
        raise ValueError(f"gradient reversal strength gamma must be finite and >= 0, got {gamma!r}")
    return GradientReversal.apply(x, gamma)


def dann_gamma(progress: float, gamma_max: float) -> float:
    """DANN schedule ``gamma(p) = gamma_max * (2 / (1 + exp(-10 p)) - 1)``.

    Args:
        progress: Training progress ``p`` (``num_timesteps / total_timesteps``). Values outside
            ``[0, 1]`` are clipped to it: SB3's learn loop may overshoot the total by one
            collection step.
        gamma_max: Maximum strength (the paper: 1.0, 0.1 for the small-GRL variant, 0 without
            an adversary).

    Returns:
        ``gamma(p)``: 0 at ``p = 0``, about ``0.987 gamma_max`` at ``p = 0.5``, about
        ``0.9999 gamma_max`` at ``p = 1``.

    Raises:
        ValueError: If ``gamma_max`` is negative or ``progress`` is not finite.
    """
    if not math.isfinite(progress):
        raise ValueError(f"training progress must be a finite number, got {progress!r}")
    if not math.isfinite(gamma_max) or gamma_max < 0.0:
        raise ValueError(f"gamma_max must be finite and >= 0, got {gamma_max!r}")
    p = min(max(float(progress), 0.0), 1.0)
    return float(gamma_max) * (2.0 / (1.0 + math.exp(-10.0 * p)) - 1.0)
