"""The auxiliary networks of the paper ("Auxiliary branch implementation").

Every network here is the same two-layer MLP shape: ``Linear(in, hidden) -> LayerNorm -> SiLU ->
Linear(hidden, out)`` (two weight layers around one hidden layer of ``hidden`` units):

| network | input | hidden | output |
| --- | --- | --- | --- |
| ``P_sem`` (:class:`SemanticProjection`) | deterministic RSSM state ``d_t`` | 512 | ``s_t``, 512 |
| ``M_ctx`` (:class:`ContextModule`) | episode-reset EMA of encoder embeddings | 512 | ``c_t``, 512 |
| ``q_h`` (:class:`HorizonHeads`), per ``h`` in ``H`` | ``[s~_{t+h|t}; c_t]`` | 512 | OpenCLIP emb., 512 |
| ``D_adv`` (:class:`TownClassifier`) | ``GRL(s_t)`` or ``GRL(f_t)`` | 256 | 2 source-town logits |
| context town head (:class:`TownClassifier`) | ``c_t`` (no reversal) | 256 | 2 source-town logits |
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

__all__ = ["AuxMLP", "SemanticProjection", "ContextModule", "HorizonHeads", "TownClassifier"]


class AuxMLP(nn.Module):
    """Two-layer MLP: ``Linear -> LayerNorm -> SiLU -> Linear``.

    Args:
        in_dim: Input features.
        hidden: Hidden units.
        out_dim: Output features.
    """

    def __init__(self, in_dim: int, hidden: int, out_dim: int):
        super().__init__()
        for name, value in (("in_dim", in_dim), ("hidden", hidden), ("out_dim", out_dim)):
            if int(value) <= 0:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        self.in_dim, self.hidden, self.out_dim = int(in_dim), int(hidden), int(out_dim)
        self.net = nn.Sequential(
            nn.Linear(self.in_dim, self.hidden),
            nn.LayerNorm(self.hidden),
            nn.SiLU(),
            nn.Linear(self.hidden, self.out_dim),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Map ``(..., in_dim)`` to ``(..., out_dim)``."""
        if x.shape[-1] != self.in_dim:
            raise ValueError(f"{type(self).__name__} expects {self.in_dim} input features, got shape "
                             f"{tuple(x.shape)}")
        return self.net(x)


class SemanticProjection(AuxMLP):
    """``s_t = P_sem(d_t)``: the semantic feature of the deterministic RSSM state."""

    def __init__(self, deter_dim: int, hidden: int = 512, out_dim: int = 512):
        super().__init__(deter_dim, hidden, out_dim)


class ContextModule(AuxMLP):
    """``c_t = M_ctx(ebar_t)``: the context feature of the causal encoder-embedding EMA."""

    def __init__(self, embed_dim: int, hidden: int = 512, out_dim: int = 512):
        super().__init__(embed_dim, hidden, out_dim)


class HorizonHeads(nn.Module):
    """Horizon-specific prediction heads ``q_h([s~_{t+h|t}; c_t])`` of the OpenCLIP embedding.

    Args:
        horizons: The rollout horizons ``H`` (positive, distinct), e.g. ``(1, 2, 3, 4, 5)``.
        sem_dim: Size of the semantic feature ``s``.
        ctx_dim: Size of the context feature ``c``.
        target_dim: Size of the OpenCLIP embedding (512 for ViT-B-32).
        hidden: Hidden units of each head.
    """

    def __init__(self, horizons: Sequence[int], sem_dim: int, ctx_dim: int, target_dim: int = 512,
                 hidden: int = 512):
        super().__init__()
        horizons = tuple(int(h) for h in horizons)
        if not horizons or min(horizons) < 1 or len(set(horizons)) != len(horizons):
            raise ValueError(f"horizons must be distinct positive integers, got {horizons!r}")
        self.horizons = horizons
        self.sem_dim, self.ctx_dim = int(sem_dim), int(ctx_dim)
        self.heads = nn.ModuleList(AuxMLP(self.sem_dim + self.ctx_dim, hidden, target_dim) for _ in horizons)

    def forward(self, index: int, sem: torch.Tensor, ctx: torch.Tensor) -> torch.Tensor:
        """Predict the target at horizon ``self.horizons[index]``.

        Args:
            index: Position of the horizon in ``self.horizons``.
            sem: ``(..., sem_dim)`` imagined semantic feature ``s~_{t+h|t}``.
            ctx: ``(..., ctx_dim)`` context ``c_t`` of the rollout's start step.

        Returns:
            ``(..., target_dim)`` unnormalised prediction (the cosine loss normalises it).
        """
        return self.heads[index](torch.cat([sem, ctx], dim=-1))


class TownClassifier(AuxMLP):
    """Source-town classifier (``D_adv`` behind a GRL, or the context-side town head).

    Args:
        in_dim: Input features.
        hidden: Hidden units (the paper: 256).
        num_towns: Number of source towns (the paper: 2, Town05 and Town06).
    """

    def __init__(self, in_dim: int, hidden: int = 256, num_towns: int = 2):
        super().__init__(in_dim, hidden, num_towns)
