"""The causal, episode-reset exponential moving average of encoder embeddings.

``ebar_t = e_t`` when step ``t`` starts an episode, else ``alpha ebar_{t-1} + (1 - alpha) e_t``
(the paper's ``alpha = 0.9``). The first step of a replayed sequence is treated as a start too:
the steps before it are not in the batch, so the EMA is truncated there, exactly as the RSSM's
posterior is started from its initial state at the first replayed step. ``ebar_t`` depends on
steps ``<= t`` only.

The whole sequence is computed at once as a lower-triangular weighted sum (one batched matrix
product instead of a Python loop over time):
``ebar_t = alpha^(t-s) e_s + sum_{k=s+1..t} (1 - alpha) alpha^(t-k) e_k`` with ``s`` the last
start at or before ``t``.
"""

from __future__ import annotations

import torch

__all__ = ["causal_ema", "causal_ema_weights"]


def causal_ema_weights(is_first: torch.Tensor, alpha: float) -> torch.Tensor:
    """Weights ``W`` with ``ebar = W @ e`` for each sequence of a batch.

    Args:
        is_first: ``(B, T)`` bool or 0/1 tensor, true where a step starts an episode.
        alpha: Smoothing coefficient in ``[0, 1)``.

    Returns:
        ``(B, T, T)`` float32 weights, lower triangular, each row summing to 1.
    """
    if not 0.0 <= alpha < 1.0:
        raise ValueError(f"EMA coefficient alpha must be in [0, 1), got {alpha!r}")
    if is_first.dim() != 2:
        raise ValueError(f"is_first must have shape (batch, time), got {tuple(is_first.shape)}")
    batch, length = is_first.shape
    first = is_first.to(torch.bool).clone()
    first[:, 0] = True
    segment = torch.cumsum(first.to(torch.int64), dim=1)                       # (B, T)
    same = segment[:, :, None] == segment[:, None, :]                          # (B, t, k)
    t = torch.arange(length, device=is_first.device)
    lag = (t[:, None] - t[None, :]).clamp(min=0).to(torch.float32)             # (t, k)
    causal = (t[None, :] <= t[:, None])                                        # k <= t
    decay = torch.pow(torch.tensor(alpha, dtype=torch.float32, device=is_first.device), lag)
    gain = torch.where(first, torch.ones((), device=is_first.device),
                       torch.full((), 1.0 - alpha, device=is_first.device))    # (B, k)
    weights = decay[None] * gain[:, None, :].to(torch.float32)
    return torch.where(same & causal[None], weights, torch.zeros((), device=is_first.device))


def causal_ema(embed: torch.Tensor, is_first: torch.Tensor, alpha: float = 0.9) -> torch.Tensor:
    """Episode-reset causal EMA over the time axis.

    Args:
        embed: ``(B, T, E)`` encoder embeddings ``e_t``.
        is_first: ``(B, T)`` episode-start flags.
        alpha: Smoothing coefficient in ``[0, 1)``.

    Returns:
        ``(B, T, E)`` ``ebar_t``, differentiable with respect to ``embed``.
    """
    if embed.dim() != 3 or embed.shape[:2] != is_first.shape:
        raise ValueError(f"embed must be (batch, time, features) matching is_first {tuple(is_first.shape)}, "
                         f"got {tuple(embed.shape)}")
    weights = causal_ema_weights(is_first, alpha).to(embed.dtype)
    return torch.bmm(weights, embed)
