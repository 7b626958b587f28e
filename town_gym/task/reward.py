r"""The paper's per-step reward (section "Reward and Episode Termination"), in one function.

.. math::

    r_t = 50 \Delta\rho_t - 10 \min(d^{lat}_t, 1.5)^2 - 20 \mathbb{1}_{wl}(t)
          - 50 \min(e^{head}_t, 0.5)^2
          - (|v^{\parallel}_t - 5.0| + 2 |v^{\perp}_t| + 2 \mathbb{1}[v^{\parallel}_t < -0.5])
          + r^{slow}_t - 20 \mathbb{1}_{off}(t) - 5 n^{inv}_t - 500 n^{col}_t
          + 200 \mathbb{1}_{goal}(t) - 0.05

Quantities (all computed by the environment from the ego state and the internal reference path):

- ``delta_progress``: raw progress increment ``rho_t - rho_{t-1}`` along the reference path, m;
  the reward clips it to ``[-0.5, 0.5]``.
- ``d_lat``: distance from the ego centre to the reference polyline, m (>= 0).
- ``e_head``: normalised heading error ``|wrap(yaw - psi_path)| / pi`` in ``[0, 1]`` (0 aligned,
  1 facing backwards), with ``psi_path`` the tangent heading at the projection point.
- ``v_par``, ``v_perp``: ego velocity in the path frame (along the tangent and to its left), m/s.
- ``wrong_lane``, ``off_road``: the indicators defined in :mod:`town_gym.road.lane_monitor`.
- ``n_invasions``, ``n_collisions``: new lane-invasion and collision events this step.
- ``goal``: the ego centre is within 2.0 m of the goal.
- ``speed_kmh`` and ``n_slow``: ego speed in km/h and the number of consecutive steps (this one
  included) below 1.0 km/h. The low-speed term is 0 at or above 1.0 km/h, -2 below it while
  ``n_slow < low_speed_steps(dt)`` and -50 once ``n_slow >= low_speed_steps(dt)``, the window of
  :mod:`town_gym.task.termination` (10 s rounded to the nearest step), so the -50 comes on the step the
  low-speed termination fires: step 200 of a stop at dt = 0.05 s, 333 at dt = 0.03 s.

The returned terms sum to the reward; the environment reports them in ``info["reward_terms"]``.
"""

from __future__ import annotations

from dataclasses import dataclass

from town_gym.task.termination import LOW_SPEED_KMH, low_speed_steps

# Weights and constants of the paper's equation.
PROGRESS_WEIGHT = 50.0
PROGRESS_CLIP = 0.5  # m per step
LATERAL_WEIGHT = 10.0
LATERAL_CAP = 1.5  # m
WRONG_LANE_PENALTY = 20.0
HEADING_WEIGHT = 50.0
HEADING_CAP = 0.5  # normalised heading error
TARGET_SPEED = 5.0  # m/s
LATERAL_SPEED_WEIGHT = 2.0
BACKWARD_SPEED = -0.5  # m/s
BACKWARD_PENALTY = 2.0
OFF_ROAD_PENALTY = 20.0
INVASION_PENALTY = 5.0
COLLISION_PENALTY = 500.0
GOAL_BONUS = 200.0
STEP_COST = 0.05
SLOW_PENALTY = 2.0
STUCK_PENALTY = 50.0

TERM_NAMES: tuple[str, ...] = (
    "progress", "lateral", "wrong_lane", "heading", "speed_tracking", "lateral_speed", "backward",
    "slow", "off_road", "invasion", "collision", "goal", "step",
)
"""Keys of the dict returned by :func:`reward_terms`, in the equation's order."""


@dataclass(frozen=True, slots=True)
class RewardInputs:
    """Raw quantities of one control step (see the module docstring for their definitions).

    Attributes:
        delta_progress: raw progress increment along the reference path, m (unclipped).
        d_lat: distance to the reference polyline, m.
        e_head: normalised heading error in ``[0, 1]``.
        v_par: velocity along the path tangent, m/s.
        v_perp: velocity across the path tangent (positive left), m/s.
        wrong_lane: the wrong-lane indicator.
        off_road: the off-road indicator.
        n_invasions: new lane-invasion events this step.
        n_collisions: new collision events this step.
        goal: the goal indicator (within 2.0 m).
        speed_kmh: ego speed, km/h.
        n_slow: consecutive steps below 1.0 km/h, this one included (0 when not slow).
    """

    delta_progress: float
    d_lat: float
    e_head: float
    v_par: float
    v_perp: float
    wrong_lane: bool
    off_road: bool
    n_invasions: int
    n_collisions: int
    goal: bool
    speed_kmh: float
    n_slow: int


def slow_term(speed_kmh: float, n_slow: int, dt: float) -> float:
    """The low-speed shaping term ``r_slow``.

    Args:
        speed_kmh: ego speed, km/h.
        n_slow: consecutive steps below 1.0 km/h including this one.
        dt: control step, s.

    Returns:
        0.0, -2.0 or -50.0 as in the paper.
    """
    if speed_kmh >= LOW_SPEED_KMH:
        return 0.0
    if n_slow >= low_speed_steps(dt):
        return -STUCK_PENALTY
    return -SLOW_PENALTY


def reward_terms(q: RewardInputs, dt: float) -> dict[str, float]:
    """The paper's reward, term by term.

    Args:
        q: the step's raw quantities.
        dt: control step, s (for the low-speed window, ``low_speed_steps(dt)`` steps).

    Returns:
        A dict with the keys of :data:`TERM_NAMES`; its values (floats) sum to the reward.
    """
    dp = q.delta_progress
    if dp > PROGRESS_CLIP:
        dp = PROGRESS_CLIP
    elif dp < -PROGRESS_CLIP:
        dp = -PROGRESS_CLIP
    d = q.d_lat if q.d_lat < LATERAL_CAP else LATERAL_CAP
    e = q.e_head if q.e_head < HEADING_CAP else HEADING_CAP
    return {
        "progress": PROGRESS_WEIGHT * dp,
        "lateral": -LATERAL_WEIGHT * d * d,
        "wrong_lane": -WRONG_LANE_PENALTY if q.wrong_lane else 0.0,
        "heading": -HEADING_WEIGHT * e * e,
        "speed_tracking": -abs(q.v_par - TARGET_SPEED),
        "lateral_speed": -LATERAL_SPEED_WEIGHT * abs(q.v_perp),
        "backward": -BACKWARD_PENALTY if q.v_par < BACKWARD_SPEED else 0.0,
        "slow": slow_term(q.speed_kmh, q.n_slow, dt),
        "off_road": -OFF_ROAD_PENALTY if q.off_road else 0.0,
        "invasion": -INVASION_PENALTY * q.n_invasions,
        "collision": -COLLISION_PENALTY * q.n_collisions,
        "goal": GOAL_BONUS if q.goal else 0.0,
        "step": -STEP_COST,
    }


def total(terms: dict[str, float]) -> float:
    """Sum the terms in :data:`TERM_NAMES` order (the reward the environment returns)."""
    r = 0.0
    for name in TERM_NAMES:
        r += terms[name]
    return r
