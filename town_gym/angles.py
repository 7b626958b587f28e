"""Angle wrapping: the one convention of the package, ``(-pi, pi]`` (``docs/architecture.md``).

:func:`wrap_angle` is the one helper: step-time computations (dynamics, reference path, follower,
start pose), the town and route builders, and the lane-index kernels of
:mod:`town_gym.road.lane_index`, which compile it with numba (``%`` keeps Python's rounding there, so
compiled and interpreted results are equal bit for bit).
"""

from __future__ import annotations

import math

_TWO_PI = 2.0 * math.pi


def wrap_angle(angle: float) -> float:
    """Wrap an angle in radians to ``(-pi, pi]``."""
    a = (angle + math.pi) % _TWO_PI  # in [0, 2 pi); numba compiles ``%`` with Python's rounding
    if a == 0.0:
        a = _TWO_PI
    return a - math.pi
