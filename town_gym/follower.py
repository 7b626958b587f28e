"""A privileged route follower: path tracking on the reference path, mapped onto the 147 actions.

It reads the environment's internal reference path, so it is an upper-bound reference driver for
tests, demos and benchmarks, not an agent of the paper's protocol.

- Steering: a Stanley-type law with curvature feed-forward, on the bounding-box centre's path
  state::

      delta = atan(L * kappa) - k_h * wrap(yaw + beta - psi_path) - atan(k_e * e_lat / (v + 1))

  with ``kappa`` the path curvature ``curvature_lead * v`` metres ahead, ``L`` the wheelbase,
  ``beta = atan(l_r * tan(atan(L * kappa)) / L)`` the side-slip the bicycle has on that curvature
  (the body of a car turning about its rear axle points outwards of the centre's tangent),
  ``e_lat`` the signed lateral offset (positive left) and ``v`` the speed. (A pure-pursuit law
  lagged the path by ~6 deg through the 9.7 m right turns of Town05 and touched the next lane on
  the exit; this one stays within 0.1 m of the path.)
- Speed: a target of ``cruise_speed`` (the reward's 5 m/s), lowered so that the lateral
  acceleration on the sharpest curvature in the next ``curve_preview`` metres stays below
  ``max_lateral_accel``; a proportional controller with a feed-forward for drag and rolling
  resistance gives the longitudinal command.
- Quantisation: both commands go through a first-order sigma-delta quantiser onto the action
  table's bins (the residual of one step is carried into the next), so that the steering
  averages to the continuous command even though the bins are coarse.

Example:
    >>> import gymnasium as gym, town_gym
    >>> from town_gym.follower import RouteFollower
    >>> env = gym.make("TownGym/Town05-v0")
    >>> obs, info = env.reset(seed=0, options={"route": "R0"})
    >>> follower = RouteFollower()
    >>> follower.reset()
    >>> obs, reward, terminated, truncated, info = env.step(follower.act(env.unwrapped))
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from town_gym.actions import STEER_BINS, control_to_index, index_to_control
from town_gym.dynamics import longitudinal_acceleration, wrap_angle


@dataclass(frozen=True)
class FollowerConfig:
    """Settings of :class:`RouteFollower`.

    Attributes:
        cruise_speed: target speed on straights, m/s.
        max_lateral_accel: lateral acceleration limit for the curve speed, m/s^2.
        curve_preview: distance ahead over which the sharpest curvature sets the speed, m.
        curvature_lead: the feed-forward curvature is read this many seconds ahead (times speed), s.
        heading_gain: ``k_h``, rad of wheel angle per rad of velocity-heading error.
        lateral_gain: ``k_e``, 1/s: the lateral correction is ``atan(k_e * e_lat / (v + 1 m/s))``.
        speed_gain: longitudinal command per m/s of speed error, 1/(m/s).
    """

    cruise_speed: float = 5.0
    max_lateral_accel: float = 2.0
    curve_preview: float = 12.0
    curvature_lead: float = 0.3
    heading_gain: float = 1.5
    lateral_gain: float = 1.5
    speed_gain: float = 0.5


class RouteFollower:
    """Path-tracking follower of the env's reference path (see the module docstring).

    Args:
        config: follower settings.
    """

    def __init__(self, config: FollowerConfig | None = None) -> None:
        self.config = config if config is not None else FollowerConfig()
        self.reset()

    def reset(self) -> None:
        """Clear the quantiser residuals (call at every env reset)."""
        self._steer_residual = 0.0
        self._long_residual = 0.0

    def control(self, env) -> tuple[float, float]:
        """The continuous commands ``(steer in [-0.5, 0.5], longitudinal in [-1, 1])``.

        Args:
            env: the unwrapped :class:`town_gym.env.TownDrivingEnv`.
        """
        cfg = self.config
        ego = env.ego
        ref = env.reference
        params = env.params
        rho = env.path_state.progress
        v = ego.speed
        ps = env.path_state
        kappa = ref.curvature_at(rho + cfg.curvature_lead * v)
        delta_ff = math.atan(params.wheelbase * kappa)
        beta_ff = math.atan(params.rear_axle_to_center * math.tan(delta_ff) / params.wheelbase)
        heading_err = wrap_angle(ego.yaw + beta_ff - ps.path_heading)
        delta = (delta_ff - cfg.heading_gain * heading_err
                 - math.atan(cfg.lateral_gain * ps.lateral / (v + 1.0)))
        steer = delta / params.max_steer_angle
        steer = max(STEER_BINS[0], min(STEER_BINS[-1], steer))
        # curve speed
        kmax = 0.0
        d = 0.0
        while d <= cfg.curve_preview:
            k = abs(ref.curvature_at(rho + d))
            if k > kmax:
                kmax = k
            d += 1.0
        v_target = cfg.cruise_speed
        if kmax > 1e-6:
            v_target = min(v_target, math.sqrt(cfg.max_lateral_accel / kmax))
        # feed-forward: the throttle that cancels the resistances at the target speed
        resist = -longitudinal_acceleration(params, v_target, 0.0, 0.0) * params.mass
        ff = resist / min(params.max_drive_force, params.max_power / max(v_target, 1e-3))
        lon = ff + cfg.speed_gain * (v_target - v)
        lon = max(-1.0, min(1.0, lon))
        return steer, lon

    def act(self, env) -> int:
        """The action index for the env's current state.

        Args:
            env: the unwrapped :class:`town_gym.env.TownDrivingEnv` (``gym.make(...).unwrapped``).

        Returns:
            An index into ``town_gym.actions.ACTION_TABLE``.
        """
        steer, lon = self.control(env)
        want_s = steer + self._steer_residual
        want_l = lon + self._long_residual
        index = control_to_index(want_s, max(want_l, 0.0), max(-want_l, 0.0))
        got_s, got_t, got_b = index_to_control(index)
        self._steer_residual = max(-0.25, min(0.25, want_s - got_s))
        self._long_residual = max(-0.1, min(0.1, want_l - (got_t - got_b)))
        return index
