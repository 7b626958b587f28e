"""DreamerV3-style learner (2023 recipe) in PyTorch with the Stable-Baselines3 API shape.

Public API: :class:`DreamerV3`, :func:`make_config`, :class:`DreamerConfig`, :data:`SIZES`, and
the extension point :class:`LossTerm` (with :class:`PosteriorContext`, :class:`TermOutput`,
:class:`FieldSpec`) for auxiliary losses, and the weights-only agent files: :func:`save_weights` writes
one, :func:`load` returns a ready agent from one (``dreamer_plugin.weights``). See ``docs/dreamer.md``.
"""

from .agent import DreamerPolicy, DreamerV3
from .config import DEFAULT_SIZE, SIZES, DreamerConfig, make_config
from .rssm import RSSM, LoggedRollout, State
from .weights import load, save_weights
from .world_model import FieldSpec, LossTerm, PosteriorContext, TermOutput, WorldModel

__all__ = [
    "DreamerV3",
    "DreamerPolicy",
    "DreamerConfig",
    "SIZES",
    "DEFAULT_SIZE",
    "make_config",
    "LossTerm",
    "PosteriorContext",
    "TermOutput",
    "FieldSpec",
    "WorldModel",
    "RSSM",
    "State",
    "LoggedRollout",
    "load",
    "save_weights",
]
