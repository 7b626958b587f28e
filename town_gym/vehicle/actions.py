"""The paper's 147-action discrete control interface, and the continuous one beside it.

An action index ``i`` in ``[0, 147)`` encodes one steering bin and one longitudinal bin::

    i = i_steer * 21 + i_long

with ``STEER_BINS[i_steer]`` the steering command in ``[-1, 1]`` (positive steers left, that is
counter-clockwise yaw in the world frame) and ``LONG_BINS[i_long]`` the longitudinal command:
a positive value is the throttle, a negative value is the brake magnitude. ``ACTION_TABLE`` holds
the resulting ``(steer, throttle, brake)`` triple of every index; it is the one place the table
lives.

``EnvConfig.action="continuous"`` replaces the table with ``Box(-1, 1, (2,), float32)``
(:data:`CONTINUOUS_SPACE_SHAPE`): ``[steer, longitudinal]``, the same commands without the bins
(steer over the full ``[-1, 1]``, where the table stops at 0.5; longitudinal positive throttle,
negative brake), driving the same dynamics (:func:`continuous_to_control`).

Example:
    >>> from town_gym.vehicle.actions import ACTION_TABLE, index_to_control, control_to_index
    >>> ACTION_TABLE.shape
    (147, 3)
    >>> index_to_control(3 * 21 + 20)
    (0.0, 1.0, 0.0)
    >>> control_to_index(0.0, 0.0, 1.0)
    63
"""

from __future__ import annotations

import numbers

import numpy as np

STEER_BINS: tuple[float, ...] = (-0.5, -0.25, -0.1, 0.0, 0.1, 0.25, 0.5)
"""Steering commands, dimensionless in ``[-1, 1]`` (scaled by ``EgoParams.max_steer_angle``)."""

LONG_BINS: tuple[float, ...] = tuple(round(k / 10, 1) for k in range(-10, 11))
"""Longitudinal commands ``-1.0, -0.9, ..., 1.0`` as exact decimals (positive throttle, negative brake)."""

ACTION_KINDS: tuple[str, ...] = ("discrete", "continuous")
"""Values of ``EnvConfig.action``."""
CONTINUOUS_SPACE_SHAPE: tuple[int, ...] = (2,)
"""Shape of the continuous action: ``[steer, longitudinal]``, each in ``[-1, 1]``."""

N_STEER: int = len(STEER_BINS)
N_LONG: int = len(LONG_BINS)
N_ACTIONS: int = N_STEER * N_LONG


def _build_table() -> np.ndarray:
    rows = []
    for steer in STEER_BINS:
        for lon in LONG_BINS:
            rows.append((steer, max(lon, 0.0), max(-lon, 0.0)))
    table = np.array(rows, dtype=np.float64)
    table.setflags(write=False)
    return table


ACTION_TABLE: np.ndarray = _build_table()
"""``(147, 3)`` read-only float64 array of ``(steer, throttle, brake)`` per action index."""

# Python-float copy of the table for the per-step path (indexing a tuple beats a numpy row).
_CONTROLS: tuple[tuple[float, float, float], ...] = tuple(
    (float(s), float(t), float(b)) for s, t, b in ACTION_TABLE
)


def validate_action(action: object) -> int:
    """Turn an action as given to ``env.step`` into a Python int index, or raise.

    Accepted: a Python or numpy integer, or a numpy array of shape ``()`` or ``(1,)`` with an
    integer dtype (what SB3 and vector envs pass), in ``[0, 147)``.

    Args:
        action: the action to check.

    Returns:
        The action index as a Python ``int``.

    Raises:
        ValueError: if the action is not an integer in ``[0, 147)`` or has the wrong shape.
    """
    if isinstance(action, (bool, np.bool_)):
        raise ValueError(f"action must be an integer index in [0, {N_ACTIONS}), got the boolean {action!r}")
    if isinstance(action, np.ndarray):
        if action.shape not in ((), (1,)):
            raise ValueError(
                f"action must be a single integer index in [0, {N_ACTIONS}); got an array of shape "
                f"{action.shape}. Pass one index per env (vector envs split the batch for you)."
            )
        if not np.issubdtype(action.dtype, np.integer):
            raise ValueError(
                f"action must be an integer index in [0, {N_ACTIONS}); got an array of dtype {action.dtype}"
            )
        action = action.reshape(()).item()
    if not isinstance(action, numbers.Integral):
        raise ValueError(
            f"action must be an integer index in [0, {N_ACTIONS}), got {action!r} of type "
            f"{type(action).__name__}. Use town_gym.vehicle.actions.control_to_index(steer, throttle, brake) "
            "to map a continuous control onto the table."
        )
    index = int(action)
    if not 0 <= index < N_ACTIONS:
        raise ValueError(f"action index {index} is out of range; valid indices are 0 .. {N_ACTIONS - 1}")
    return index


def index_to_control(index: int) -> tuple[float, float, float]:
    """Map an action index to its control triple.

    Args:
        index: action index in ``[0, 147)``.

    Returns:
        ``(steer, throttle, brake)``: steer in ``[-0.5, 0.5]``, throttle and brake in ``[0, 1]``,
        at most one of throttle and brake non-zero.

    Raises:
        ValueError: if ``index`` is not an integer in range.
    """
    return _CONTROLS[validate_action(index)]


def _nearest(bins: tuple[float, ...], value: float) -> int:
    best = 0
    best_err = abs(bins[0] - value)
    for k in range(1, len(bins)):
        err = abs(bins[k] - value)
        if err < best_err:  # strict: ties go to the lower bin
            best, best_err = k, err
    return best


def control_to_index(steer: float, throttle: float, brake: float) -> int:
    """Map a control triple to the action index of the nearest bins.

    The longitudinal command is ``throttle - brake``. Exact bin values map to their own index,
    so ``control_to_index(*index_to_control(i)) == i`` for every ``i``. Any other value maps to
    the nearest bin (steer and longitudinal command independently; values beyond the outer bins
    map to the outer bins; an exact tie goes to the lower bin).

    Args:
        steer: steering command, nominally in ``[-1, 1]`` (positive left).
        throttle: throttle in ``[0, 1]``.
        brake: brake magnitude in ``[0, 1]``.

    Returns:
        The action index in ``[0, 147)``.

    Raises:
        ValueError: if any input is not a finite number.
    """
    values = (steer, throttle, brake)
    for name, value in zip(("steer", "throttle", "brake"), values, strict=True):
        if not isinstance(value, numbers.Real) or not np.isfinite(value):
            raise ValueError(f"{name} must be a finite number, got {value!r}")
    i_steer = _nearest(STEER_BINS, float(steer))
    i_long = _nearest(LONG_BINS, float(throttle) - float(brake))
    return i_steer * N_LONG + i_long


def continuous_to_control(action: object) -> tuple[float, float, float]:
    """Map a continuous action ``[steer, longitudinal]`` to its control triple.

    Each entry is clipped to ``[-1, 1]`` (as Gymnasium's continuous control envs do; SB3 clips
    PPO's Gaussian actions the same way). The longitudinal entry is the throttle when positive and
    the brake magnitude when negative, as in the discrete table, so
    ``continuous_to_control([s, l]) == index_to_control(i)`` whenever ``(s, l)`` are the bins of ``i``.

    Args:
        action: an array-like of two finite numbers (any float or int dtype).

    Returns:
        ``(steer, throttle, brake)``: steer in ``[-1, 1]``, throttle and brake in ``[0, 1]``, at
        most one of them non-zero.

    Raises:
        ValueError: if the action is not two finite numbers.
    """
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(f"a continuous action is two numbers [steer, longitudinal], got {action!r}") from err
    if a.shape != CONTINUOUS_SPACE_SHAPE:
        raise ValueError(
            f"a continuous action has shape {CONTINUOUS_SPACE_SHAPE} ([steer, longitudinal]); got shape "
            f"{a.shape}. Pass one action per env (vector envs split the batch for you)."
        )
    if not np.isfinite(a).all():
        raise ValueError(f"a continuous action must be finite, got {a.tolist()}")
    steer = min(1.0, max(-1.0, float(a[0])))
    lon = min(1.0, max(-1.0, float(a[1])))
    return steer, (lon if lon > 0.0 else 0.0), (-lon if lon < 0.0 else 0.0)
