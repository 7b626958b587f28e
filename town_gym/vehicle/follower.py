"""A privileged route follower: path tracking on the reference path, mapped onto the 147 actions.

It reads the environment's internal reference path, so it is an upper-bound reference driver for
tests, demos and benchmarks, not an agent of the paper's protocol. It is written against the
path's geometry (curvature ahead), not against particular routes, so that any route whose
curves a car can drive at walking-to-town speeds is followed.

- Steering: a Stanley-type law with curvature feed-forward, on the centre of mass's path state::

      delta = atan(L * kappa) + K_us * v^2 * kappa - k_h * wrap(yaw + slip - psi_path)
              - atan(k_e * e_lat / (v + 1))

  with ``kappa`` the path curvature ``curvature_lead * v`` metres ahead (a short lead for the
  steering actuator's rate limit), ``L`` the wheelbase, ``K_us`` the single-track model's
  understeer gradient (rad per m/s^2, from the cornering stiffnesses), ``yaw + slip`` the
  direction the centre actually moves in, ``e_lat`` the signed lateral offset (positive left)
  and ``v`` the speed. The wheel angle is turned into a steer command through the car's
  speed-dependent steering curve (:func:`town_gym.vehicle.dynamics.steering_fraction`). The gains
  were chosen on synthetic paths (90 deg turns of 6 and 8 m radius, a 5 m hairpin, an S-bend, a
  roundabout, a 40 m highway curve, at cruise speeds of 5 to 25 m/s), where the centre stays
  within 0.2 m of the path (``tests/town_gym/test_follower.py``); the former gains (0.3 s lead,
  1.5 and 1.5, one curvature-limited speed over the next 12 m) left 0.27-0.43 m on the same
  paths.
- Speed: a curvature-planned target. Each curve ahead allows ``sqrt(max_lateral_accel /
  |kappa|)``; a point ``d`` metres ahead allows that plus what braking at ``plan_decel`` over
  ``d`` sheds, ``sqrt(v_curve^2 + 2 * plan_decel * d)``; the target is the least of these over
  the braking distance from ``cruise_speed``, and never above ``cruise_speed``. A proportional
  controller with a feed-forward for drag and rolling resistance gives the longitudinal command.
- Other road users (when the env has traffic or pedestrians, :mod:`town_gym.road_users.traffic`): the
  nearest road user in the corridor ahead (within ``corridor_margin`` of the car's half width
  plus its own of the reference path over the next ``look_ahead`` metres, at its present
  position or where it will be ``predict_time`` seconds on) is a leader; the speed target is
  then capped by the same IDM law the traffic drives by (:func:`town_gym.vehicle.behavior.idm_acceleration`,
  reached in ``idm_horizon`` seconds), with a full brake when the gap closes to
  ``emergency_gap``. Before the route enters a junction the follower stops at the line until the
  junction's first-come-first-served rule grants the ego its turn
  (:attr:`town_gym.road_users.traffic.Traffic.ego_granted`), signalling the route's junction lanes
  (:meth:`town_gym.road_users.traffic.Traffic.signal`) so that it waits only for the cars in its way.
- Quantisation: both commands go through a first-order sigma-delta quantiser onto the action
  table's bins (the residual of one step is carried into the next), so that the commands
  average to the continuous ones even though the bins are coarse (the steering actuator's rate
  limit smooths the alternation further).

Example:
    >>> import gymnasium as gym, town_gym
    >>> from town_gym.vehicle.follower import RouteFollower
    >>> env = gym.make("TownGym/Town05-v0")
    >>> obs, info = env.reset(seed=0, options={"route": "R0"})
    >>> follower = RouteFollower()
    >>> follower.reset()
    >>> obs, reward, terminated, truncated, info = env.step(follower.act(env.unwrapped))
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from town_gym.angles import wrap_angle
from town_gym.vehicle.actions import STEER_BINS, control_to_index, index_to_control
from town_gym.vehicle.behavior import STOP_MARGIN, idm_acceleration
from town_gym.vehicle.dynamics import (
    drive_force,
    longitudinal_acceleration,
    steering_fraction,
    understeer_gradient,
)


@dataclass(frozen=True)
class FollowerConfig:
    """Settings of :class:`RouteFollower`.

    Attributes:
        cruise_speed: target speed on straights, m/s (the reward's 5 m/s).
        max_lateral_accel: lateral acceleration allowed in curves, m/s^2 (2.0, a comfortable
            fifth of the tyres' grip).
        plan_decel: deceleration the speed plan assumes when it brakes for a curve ahead,
            m/s^2.
        preview_step: spacing of the curvature samples of the speed plan, m.
        curvature_lead: the feed-forward curvature is read this many seconds ahead (times speed), s.
        heading_gain: ``k_h``, rad of wheel angle per rad of velocity-heading error.
        lateral_gain: ``k_e``, 1/s: the lateral correction is ``atan(k_e * e_lat / (v + 1 m/s))``.
        speed_gain: longitudinal command per m/s of speed error, 1/(m/s).
        look_ahead: length of the corridor searched for road users ahead, m.
        corridor_margin: lateral clearance added to both half widths in the corridor test, m.
        predict_time: road users are also tested where they will be after this time at their
            present velocity, s (catches a walker stepping out or a car cutting in).
        idm_horizon: the speed target is the present speed plus the IDM acceleration times this, s.
        emergency_gap: a gap below this brakes fully, m.
    """

    cruise_speed: float = 5.0
    max_lateral_accel: float = 2.0
    plan_decel: float = 1.5
    preview_step: float = 0.5
    curvature_lead: float = 0.05
    heading_gain: float = 3.0
    lateral_gain: float = 6.0
    speed_gain: float = 0.5
    look_ahead: float = 40.0
    corridor_margin: float = 0.5
    predict_time: float = 1.0
    idm_horizon: float = 0.5
    emergency_gap: float = 1.0


class RouteFollower:
    """Path-tracking follower of the env's reference path (see the module docstring).

    Args:
        config: follower settings.
    """

    def __init__(self, config: FollowerConfig | None = None) -> None:
        self.config = config if config is not None else FollowerConfig()
        self._entries: dict = {}
        self.reset()

    def reset(self) -> None:
        """Clear the quantiser residuals (call at every env reset)."""
        self._steer_residual = 0.0
        self._long_residual = 0.0

    def target_speed(self, reference, progress: float) -> float:
        """The speed plan's target at arc length ``progress`` of a reference path, m/s.

        Args:
            reference: the env's :class:`town_gym.routes.reference_path.ReferencePath`.
            progress: arc length of the car's projection, m.
        """
        cfg = self.config
        a_lat = cfg.max_lateral_accel
        two_a = 2.0 * cfg.plan_decel
        v2 = cfg.cruise_speed * cfg.cruise_speed
        horizon = v2 / two_a  # beyond it even a straight-on stop from cruise speed fits
        d = 0.0
        while d <= horizon:
            k = abs(reference.curvature_at(progress + d))
            if k * (v2 - two_a * d) > a_lat:  # this curve asks for less than the plan so far
                v2 = a_lat / k + two_a * d
            d += cfg.preview_step
        return math.sqrt(v2)

    def control(self, env) -> tuple[float, float]:
        """The continuous commands ``(steer in [-0.5, 0.5], longitudinal in [-1, 1])``.

        Args:
            env: the unwrapped :class:`town_gym.env.TownDrivingEnv`.
        """
        cfg = self.config
        ego = env.ego
        ref = env.reference
        params = env.params
        ps = env.path_state
        rho = ps.progress
        v = ego.speed
        kappa = ref.curvature_at(rho + cfg.curvature_lead * v)
        heading_err = wrap_angle(ego.yaw + ego.slip - ps.path_heading)
        delta = (math.atan(params.wheelbase * kappa) + understeer_gradient(params) * v * v * kappa
                 - cfg.heading_gain * heading_err - math.atan(cfg.lateral_gain * ps.lateral / (v + 1.0)))
        steer = delta / (params.max_steer_angle * steering_fraction(params, ego.v_long))
        steer = max(STEER_BINS[0], min(STEER_BINS[-1], steer))
        v_target = self.target_speed(ref, rho)
        traffic = getattr(env, "traffic", None)
        if traffic is not None:
            traffic.signal(self._route_junction_lanes(env))  # the turn signal: where it will go
            lead = self.leader(env)
            if lead is not None:
                gap, v_lead = lead
                if gap < cfg.emergency_gap:
                    return steer, -1.0
                a = idm_acceleration(v, v_target, gap, v_lead)
                v_target = min(v_target, max(0.0, v + a * cfg.idm_horizon))
                if v_target == 0.0 and v < 0.5:
                    return steer, -1.0  # hold the car at rest
        # feed-forward: the throttle that cancels the resistances at the target speed
        resist = -longitudinal_acceleration(params, v_target, 0.0, 0.0) * params.mass
        ff = resist / drive_force(params, v_target, 1.0)
        lon = ff + cfg.speed_gain * (v_target - v)
        lon = max(-1.0, min(1.0, lon))
        return steer, lon

    def _route_junction_lanes(self, env) -> frozenset:
        """The route's junction lanes (cached per route)."""
        key = ("lanes", env.town.name, env.route.name)
        hit = self._entries.get(key)
        if hit is None:
            junction = env.town.junction_lanes
            hit = self._entries[key] = frozenset(lid for lid in env.route.lanes if lid in junction)
        return hit

    def _junction_entries(self, env) -> list[float]:
        """Arc lengths of the route's path where it enters a junction lane, m (cached per route)."""
        route = env.route
        key = (env.town.name, route.name)
        hit = self._entries.get(key)
        if hit is None:
            junction = env.town.junction_lanes
            inside = [route.lanes[k] in junction for k in route.lane_of_point]
            hit = self._entries[key] = [float(route.s[j]) for j in range(1, len(inside))
                                        if inside[j] and not inside[j - 1]]
        return hit

    def leader(self, env) -> tuple[float, float] | None:
        """``(gap in m, speed along the path in m/s)`` of what the car must follow, or ``None``.

        The nearest road user in the corridor ahead (see the module docstring), or the junction's
        line while the ego's turn has not come.
        """
        cfg = self.config
        ego, ps, route = env.ego, env.path_state, env.route
        rho = ps.progress
        hl = 0.5 * ego.length
        best: tuple[float, float] | None = None
        s = route.s
        i0 = int(np.searchsorted(s, rho))
        i1 = int(np.searchsorted(s, rho + cfg.look_ahead))
        pts = route.path[i0:i1 + 1]
        if len(pts):
            for u in env.vehicles:
                if abs(u.x - ego.x) > cfg.look_ahead + 5.0 or abs(u.y - ego.y) > cfg.look_ahead + 5.0:
                    continue
                if not env.traffic.interacts(env.lane_state.lane, u):
                    continue
                c, sn = math.cos(u.yaw), math.sin(u.yaw)
                reach = 0.5 * ego.width + 0.5 * u.width + cfg.corridor_margin
                for t in (0.0, cfg.predict_time):
                    px, py = u.x + c * u.speed * t, u.y + sn * u.speed * t
                    d2 = (pts[:, 0] - px) ** 2 + (pts[:, 1] - py) ** 2
                    j = int(np.argmin(d2))
                    if d2[j] > reach * reach:
                        continue
                    k = i0 + j
                    along = float(s[k]) - rho
                    if along <= 0.0:
                        continue
                    head = float(route.heading[k])
                    rel = u.yaw - head
                    ext = 0.5 * (u.length * abs(math.cos(rel)) + u.width * abs(math.sin(rel)))
                    gap = along - hl - ext
                    v_along = max(0.0, u.speed * math.cos(u.yaw - head)) if t == 0.0 else 0.0
                    if best is None or gap < best[0]:
                        best = (gap, v_along)
                    break
        if not env.traffic.ego_granted and env.lane_state.lane not in env.town.junction_lanes:
            for entry in self._junction_entries(env):
                if entry > rho + hl - 0.5:  # the front is not in yet
                    gap = entry - rho - hl - STOP_MARGIN
                    if best is None or gap < best[0]:
                        best = (gap, 0.0)
                    break
        return best

    def act(self, env) -> int:
        """The action index for the env's current state.

        Args:
            env: the unwrapped :class:`town_gym.env.TownDrivingEnv` (``gym.make(...).unwrapped``).

        Returns:
            An index into ``town_gym.vehicle.actions.ACTION_TABLE``.
        """
        steer, lon = self.control(env)
        want_s = steer + self._steer_residual
        want_l = lon + self._long_residual
        index = control_to_index(want_s, max(want_l, 0.0), max(-want_l, 0.0))
        got_s, got_t, got_b = index_to_control(index)
        self._steer_residual = max(-0.25, min(0.25, want_s - got_s))
        self._long_residual = max(-0.1, min(0.1, want_l - (got_t - got_b)))
        return index
