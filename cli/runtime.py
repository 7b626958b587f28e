"""Process settings the CLI makes before it builds or loads a model.

The algorithms never set them (``dreamer_plugin`` leaves the thread count to its caller); the run
config records them (``torch_threads``), so training, validation and evaluation of a run use the
same ones.
"""

from __future__ import annotations

__all__ = ["set_torch_threads"]


def set_torch_threads(n: int) -> None:
    """``torch.set_num_threads(n)`` when ``n`` > 0 (0 leaves torch's default).

    On a shared CPU one thread avoids the contention that makes small networks many times slower.
    """
    if n > 0:
        import torch

        torch.set_num_threads(n)
