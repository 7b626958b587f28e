"""Episode termination: the paper's modes, their thresholds and timers.

The events the modes are built on live in their own modules: **collision** (the ego box overlaps
a solid structure or another vehicle) in :mod:`town_gym.road.collision`, **off-road**, **wrong lane**
and **lane invasion** in :mod:`town_gym.road.lane_monitor`. This module owns every threshold of the
modes, among them the low-speed window and the episode horizon, which the reward
(:mod:`town_gym.task.reward`), the state observation, the config and the registered ids import from
here. Two more events:

- **goal**: the ego centre is within ``GOAL_RADIUS`` (2.0 m) of the route's goal point.
- **past-goal overshoot**: the ego's progress along the reference path exceeds the goal's arc
  length plus ``OVERSHOOT_MARGIN`` (2.0 m) without the goal having been reached. The progress is
  the projection onto the polyline, extrapolated along the last segment beyond its end, so a car
  that passes the goal more than 2 m to its side (and so never comes within 2 m of it) ends by
  overshoot as soon as it is 2 m past the goal along the path.

Timers (``dt`` the control step; ``t = 1, 2, ...`` the step count since reset; a duration in
seconds is ``steps_for(seconds, dt)`` steps, rounded to the nearest step, for every timer):

- off-road ends the episode after ``OFF_ROAD_SECONDS`` (1.0 s, 20 steps) of continuous off-road,
  wrong-lane after ``WRONG_LANE_SECONDS`` (3.0 s, 60 steps) of continuous wrong lane. Both are
  lane-based and only count steps after the ``GRACE_SECONDS`` (1.0 s, 20 steps) grace period: a
  car off the road from reset ends at step 40. The reward's indicators are not affected by the
  grace period.
- low-speed ends the episode on the step where the speed has been below ``LOW_SPEED_KMH``
  (1.0 km/h) for ``low_speed_steps(dt)`` consecutive steps (``LOW_SPEED_SECONDS``, 10 s: 200
  steps at dt = 0.05 s, 333 at 0.03 s), counted from reset (no grace): a car held on full brake
  from rest ends at step 200. The reward's -50 fires on the same step.
- timeout truncates at ``max_steps`` (``MAX_STEPS``, 2000) steps; it is a truncation, not a
  termination.

When several modes fire on the same step, the first of ``MODES`` wins: collision, goal, off_road,
wrong_lane, low_speed, overshoot. ``info["termination"]`` holds the mode name, ``"timeout"`` for
the truncation, and ``None`` while the episode runs.
"""

from __future__ import annotations

GOAL_RADIUS = 2.0  # m
OFF_ROAD_SECONDS = 1.0  # s
WRONG_LANE_SECONDS = 3.0  # s
LOW_SPEED_SECONDS = 10.0  # s
LOW_SPEED_KMH = 1.0  # km/h
GRACE_SECONDS = 1.0  # s
OVERSHOOT_MARGIN = 2.0  # m
MAX_STEPS = 2000
"""The paper's episode horizon, control steps (``EnvConfig.max_steps`` and the registered ids)."""

MODES: tuple[str, ...] = ("collision", "goal", "off_road", "wrong_lane", "low_speed", "overshoot")
"""Termination modes in priority order; ``"timeout"`` is the truncation."""
TIMEOUT = "timeout"


def steps_for(seconds: float, dt: float) -> int:
    """Number of control steps in ``seconds`` at step ``dt``, s (rounded to the nearest step)."""
    return int(round(seconds / dt))


def low_speed_steps(dt: float) -> int:
    """The low-speed window in control steps at step ``dt``, s: the termination's and the reward's."""
    return steps_for(LOW_SPEED_SECONDS, dt)


class TerminationTracker:
    """Timers and the decision of the termination mode, one instance per environment.

    Args:
        dt: control step, s.
        max_steps: truncation horizon, steps.
    """

    def __init__(self, dt: float, max_steps: int = MAX_STEPS) -> None:
        self.dt = dt
        self.max_steps = max_steps
        self.grace_steps = steps_for(GRACE_SECONDS, dt)
        self.off_road_steps = steps_for(OFF_ROAD_SECONDS, dt)
        self.wrong_lane_steps = steps_for(WRONG_LANE_SECONDS, dt)
        self.low_speed_steps = low_speed_steps(dt)
        self.reset()

    def reset(self) -> None:
        """Zero the step count and the timers (called on every env reset)."""
        self.t = 0
        self.n_off = 0
        self.n_wrong = 0
        self.n_slow = 0

    def update(
        self,
        *,
        off_road: bool,
        wrong_lane: bool,
        speed_kmh: float,
        n_collisions: int,
        goal: bool,
        overshoot: bool,
    ) -> tuple[str | None, bool]:
        """Advance one step and decide whether the episode ends.

        Args:
            off_road: the off-road indicator of this step.
            wrong_lane: the wrong-lane indicator of this step.
            speed_kmh: ego speed after the step, km/h.
            n_collisions: new collision events this step.
            goal: the goal indicator of this step.
            overshoot: progress beyond the goal's arc length plus the margin.

        Returns:
            ``(mode, truncated)``: ``mode`` is one of ``MODES``, ``"timeout"`` or ``None``;
            ``truncated`` is True only for the timeout (and only when no mode fired).
        """
        self.t += 1
        lane_clock = self.t > self.grace_steps
        self.n_off = self.n_off + 1 if (off_road and lane_clock) else 0
        self.n_wrong = self.n_wrong + 1 if (wrong_lane and lane_clock) else 0
        self.n_slow = self.n_slow + 1 if speed_kmh < LOW_SPEED_KMH else 0
        if n_collisions > 0:
            return "collision", False
        if goal:
            return "goal", False
        if self.n_off >= self.off_road_steps:
            return "off_road", False
        if self.n_wrong >= self.wrong_lane_steps:
            return "wrong_lane", False
        if self.n_slow >= self.low_speed_steps:
            return "low_speed", False
        if overshoot:
            return "overshoot", False
        if self.t >= self.max_steps:
            return TIMEOUT, True
        return None, False
