"""Ego vehicle: parameters, state and the kinematic bicycle step.

The ego is a Tesla-Model-3-sized car driven through CARLA-like controls (steer, throttle, brake).
The model is a kinematic bicycle whose reference point is the centre of the bounding box
(``EgoState.x, EgoState.y``), placed ``EgoParams.rear_axle_to_center`` metres ahead of the rear
axle, with the real wheelbase as wheelbase (highway-env's ``Vehicle`` uses the car length)::

    beta     = atan(l_r * tan(delta) / L)            side-slip angle of the reference point
    x'       = v * cos(yaw + beta)
    y'       = v * sin(yaw + beta)
    yaw'     = v * cos(beta) * tan(delta) / L
    m * v'   = throttle * min(F_max, P_max / v) - c_d * v**2 - c_rr * m * g - brake * m * a_brake

with ``delta = steer * max_steer_angle`` (no steering lag), ``l_r`` the rear-axle-to-centre
distance and ``L`` the wheelbase. The resistances and the brake only decelerate: the speed
clamps at 0 and never turns negative (braking never reverses the car; there is no reverse gear).
One step integrates the speed with explicit Euler and the pose with the mean speed of the step and
the mid-step heading (second order in the pose).

Frames follow ``docs/architecture.md``: x east, y north, yaw counter-clockwise from +x in
radians, wrapped to ``(-pi, pi]``; speeds in m/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

_TWO_PI = 2.0 * math.pi


def wrap_angle(angle: float) -> float:
    """Wrap an angle in radians to ``(-pi, pi]``."""
    a = math.fmod(angle + math.pi, _TWO_PI)
    if a <= 0.0:
        a += _TWO_PI
    return a - math.pi


@dataclass(frozen=True)
class EgoParams:
    """Physical parameters of the ego car (defaults: a Tesla Model 3, rear-wheel drive).

    Attributes:
        length: bounding-box length, m (Model 3: 4.72 m).
        width: bounding-box width, m (Model 3: 2.09 m including the mirrors, 1.85 m without);
            the collision box uses it.
        wheelbase: distance between the axles, m (Model 3: 2.875 m). Used as the bicycle's
            wheelbase.
        rear_axle_to_center: distance from the rear axle forward to the bounding-box centre, m
            (Model 3: rear overhang about 0.98 m, so 4.72 / 2 - 0.98 = 1.38 m).
        max_steer_angle: front-wheel angle at steer = 1, rad. 70 deg (1.2217 rad), the front-wheel
            ``max_steer_angle`` of CARLA's Model 3 blueprint, mapped linearly (CARLA's
            speed-dependent steering curve is not modelled). The action table uses at most
            steer = 0.5, i.e. 35 deg, a path radius of about 4.1 m at the bounding-box centre;
            steer 0.25 is 17.5 deg (9.2 m) and steer 0.1 is 7 deg (23.4 m).
        mass: vehicle mass with driver, kg (CARLA's Model 3: 1845 kg).
        max_drive_force: traction-limited drive force at full throttle and low speed, N
            (8500 N gives about 4.6 m/s^2 from rest, 0-100 km/h in about 6.5 s).
        max_power: drive power at full throttle, W (200 kW); above ``max_power / max_drive_force``
            (23.5 m/s) the drive force is power-limited.
        drag_coefficient: aerodynamic drag ``0.5 * rho * C_d * A``, N / (m/s)^2
            (rho 1.225 kg/m^3, C_d 0.23, A 2.22 m^2: 0.313).
        rolling_resistance: rolling-resistance coefficient ``c_rr``, dimensionless (0.011).
        gravity: gravitational acceleration, m/s^2.
        max_brake_decel: deceleration at full brake, m/s^2 (8.0, a dry-road emergency stop).
    """

    length: float = 4.72
    width: float = 2.09
    wheelbase: float = 2.875
    rear_axle_to_center: float = 1.38
    max_steer_angle: float = math.radians(70.0)
    mass: float = 1845.0
    max_drive_force: float = 8500.0
    max_power: float = 200_000.0
    drag_coefficient: float = 0.313
    rolling_resistance: float = 0.011
    gravity: float = 9.81
    max_brake_decel: float = 8.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"EgoParams.{f.name} must be a finite number, got {value!r}")
        positive = ("length", "width", "wheelbase", "max_steer_angle", "mass", "max_drive_force",
                    "max_power", "max_brake_decel", "gravity")
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise ValueError(f"EgoParams.{name} must be > 0, got {getattr(self, name)!r}")
        if not 0.0 <= self.rear_axle_to_center <= self.wheelbase:
            raise ValueError("EgoParams.rear_axle_to_center must lie in [0, wheelbase]")
        if self.max_steer_angle >= math.pi / 2:
            raise ValueError("EgoParams.max_steer_angle must be below pi/2 rad (90 deg)")
        if self.drag_coefficient < 0.0 or self.rolling_resistance < 0.0:
            raise ValueError("EgoParams.drag_coefficient and rolling_resistance must be >= 0")


@dataclass(frozen=True, slots=True)
class EgoState:
    """Kinematic state of a car (the ego, or another vehicle when traffic is on).

    Attributes:
        x: bounding-box centre, east, m.
        y: bounding-box centre, north, m.
        yaw: heading of the car body, rad, counter-clockwise from +x, in ``(-pi, pi]``.
        speed: speed of the reference point, m/s, never negative.
        length: bounding-box length, m.
        width: bounding-box width, m.
        steer_angle: front-wheel angle applied during the last step, rad (positive left).
        slip: side-slip angle of the reference point's velocity relative to the body, rad.
        acceleration: longitudinal acceleration during the last step, m/s^2.
    """

    x: float
    y: float
    yaw: float
    speed: float
    length: float
    width: float
    steer_angle: float = 0.0
    slip: float = 0.0
    acceleration: float = 0.0
    _corners: tuple = field(default=(), repr=False, compare=False)

    @property
    def velocity_heading(self) -> float:
        """Direction of the reference point's velocity, rad (yaw plus side-slip)."""
        return self.yaw + self.slip

    @property
    def vx(self) -> float:
        """World-frame velocity east, m/s."""
        return self.speed * math.cos(self.yaw + self.slip)

    @property
    def vy(self) -> float:
        """World-frame velocity north, m/s."""
        return self.speed * math.sin(self.yaw + self.slip)

    def corners(self) -> tuple[tuple[float, float], ...]:
        """The bounding box's corners in the world frame, m.

        Returns:
            Four ``(x, y)`` points in the order front-left, front-right, rear-right, rear-left.
        """
        if self._corners:
            return self._corners
        c = math.cos(self.yaw)
        s = math.sin(self.yaw)
        hl = 0.5 * self.length
        hw = 0.5 * self.width
        ax, ay = hl * c, hl * s  # half-length along the body
        bx, by = -hw * s, hw * c  # half-width to the left
        x, y = self.x, self.y
        pts = (
            (x + ax + bx, y + ay + by),
            (x + ax - bx, y + ay - by),
            (x - ax - bx, y - ay - by),
            (x - ax + bx, y - ay + by),
        )
        object.__setattr__(self, "_corners", pts)
        return pts


def initial_state(params: EgoParams, x: float, y: float, yaw: float, speed: float = 0.0) -> EgoState:
    """An ego state at rest (or at ``speed``) with the car's dimensions.

    Args:
        params: the car's parameters.
        x: centre east, m.
        y: centre north, m.
        yaw: heading, rad.
        speed: initial speed, m/s (>= 0).

    Returns:
        The state.
    """
    if speed < 0.0:
        raise ValueError(f"speed must be >= 0 (there is no reverse), got {speed}")
    return EgoState(float(x), float(y), wrap_angle(float(yaw)), float(speed), params.length, params.width)


def longitudinal_acceleration(params: EgoParams, speed: float, throttle: float, brake: float) -> float:
    """Net longitudinal acceleration, m/s^2, before the clamp at zero speed.

    Args:
        params: the car's parameters.
        speed: current speed, m/s (>= 0).
        throttle: throttle in ``[0, 1]``.
        brake: brake magnitude in ``[0, 1]``.

    Returns:
        ``(F_drive - F_drag - F_roll) / m - brake * a_brake``; at rest the resistances are zero.
    """
    m = params.mass
    drive = 0.0
    if throttle > 0.0:
        f_max = params.max_drive_force
        if speed * f_max > params.max_power:
            f_max = params.max_power / speed
        drive = throttle * f_max
    resist = 0.0
    if speed > 0.0:
        resist = params.drag_coefficient * speed * speed + params.rolling_resistance * m * params.gravity
    return (drive - resist) / m - brake * params.max_brake_decel


def step(
    params: EgoParams, state: EgoState, steer: float, throttle: float, brake: float, dt: float
) -> EgoState:
    """Advance the ego by one control step.

    Args:
        params: the car's parameters.
        state: the current state.
        steer: steering command in ``[-1, 1]`` (positive left), clipped to that range.
        throttle: throttle in ``[0, 1]``, clipped.
        brake: brake magnitude in ``[0, 1]``, clipped.
        dt: step length, s.

    Returns:
        The next state. Its speed is ``max(0, v + a * dt)``: braking or coasting stops the car
        and never reverses it.
    """
    steer = -1.0 if steer < -1.0 else (1.0 if steer > 1.0 else steer)
    throttle = 0.0 if throttle < 0.0 else (1.0 if throttle > 1.0 else throttle)
    brake = 0.0 if brake < 0.0 else (1.0 if brake > 1.0 else brake)
    v0 = state.speed
    accel = longitudinal_acceleration(params, v0, throttle, brake)
    v1 = v0 + accel * dt
    if v1 < 0.0:
        v1 = 0.0
        accel = -v0 / dt
    delta = steer * params.max_steer_angle
    tan_delta = math.tan(delta)
    beta = math.atan(params.rear_axle_to_center * tan_delta / params.wheelbase)
    v_mean = 0.5 * (v0 + v1)
    dyaw = v_mean * math.cos(beta) * tan_delta / params.wheelbase * dt
    heading = state.yaw + 0.5 * dyaw + beta
    x = state.x + v_mean * math.cos(heading) * dt
    y = state.y + v_mean * math.sin(heading) * dt
    return EgoState(x, y, wrap_angle(state.yaw + dyaw), v1, state.length, state.width, delta, beta, accel)
