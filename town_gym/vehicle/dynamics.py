"""Ego vehicle: parameters, state and a friction-limited dynamic single-track (bicycle) model.

The ego is a Tesla Model 3 (rear-wheel drive) driven through CARLA-like controls (steer, throttle,
brake). ``docs/dynamics.md`` derives the model, lists every parameter with its source and shows
its behaviour; this docstring is the summary.

State (body frame at the centre of mass, which sits at the bounding-box centre
``EgoState.x, EgoState.y``, ``l_r`` ahead of the rear axle and ``l_f = L - l_r`` behind the front
one): forward velocity ``u``, lateral velocity ``w`` (positive left), yaw rate ``r`` and the
front-wheel angle ``delta``. ``EgoState`` stores them as ``speed = hypot(u, w)``,
``slip = atan2(w, u)``, ``yaw_rate`` and ``steer_angle``. Equations of motion::

    m (u' - w r) = F_xf cos(delta) - F_yf sin(delta) + F_xr - c_d V u
    m (w' + u r) = F_xf sin(delta) + F_yf cos(delta) + F_yr - c_d V w
    I_z r'       = l_f (F_xf sin(delta) + F_yf cos(delta)) - l_r F_yr

with ``V = hypot(u, w)`` (the aerodynamic drag acts along the velocity). Each axle's tyre force
``(F_x, F_y)`` stays inside its friction circle of radius ``mu F_z`` (static load split, no load
transfer): the longitudinal force (rear drive, brakes split by axle load, rolling resistance) is
capped at ``mu F_z`` (ideal traction control and ABS), and the lateral force is a Fiala brush
tyre whose peak is what is left, ``F_y,max = sqrt((mu F_z)^2 - F_x^2)``::

    z   = v_lat / max(|v_long|, LOW_SPEED_SLIP)        (tan of the slip angle, wheel frame)
    F_y = -C z (1 - |k| / 3 + k^2 / 27),  k = C z / F_y,max     if |k| < 3
    F_y = -F_y,max sign(z)                                     otherwise (sliding)

So the total horizontal tyre force never exceeds ``mu m g``: no manoeuvre exceeds ``mu g``.

Low speed: the slip angle ``atan(v_lat / |v_long|)`` is singular at standstill. Below
``LOW_SPEED_SLIP`` the denominator is held at that speed, so a tyre acts as a stiff lateral
damper (the lateral slip velocities decay in about 20 ms): the car follows the kinematic bicycle
``w = u l_r tan(delta) / L``, ``r = u tan(delta) / L`` about its centre, to within 1 % in radius
at walking pace, and still cannot ask its tyres for more than friction (a switched or blended
kinematic model can: it reached 3.4 g as a spinning car slowed through the blend).

Steering (CARLA 0.9's Unreal Engine 4 PhysX vehicle): the wheel angle's target is
``steer * max_steer_angle * f(u)``, with ``f`` the speed-dependent steering curve
(``EgoParams.steering_curve``, forward speed in km/h), and the wheel angle moves towards it at
``steer_rise_rate * max_steer_angle`` rad/s away from centre and ``steer_fall_rate *
max_steer_angle`` rad/s back towards it.

Integration: explicit Euler on the velocities in equal substeps of at most ``SUBSTEP`` s (fewer
when stiffer tyres ask for shorter ones), the pose with the substep's mean velocity and
mid-substep heading. Brakes and rolling resistance stop the wheels but never reverse them (no
reverse gear); only a car sliding after a spin moves backwards relative to its body. ``step``
is a pure function of its arguments.

Frames follow ``docs/architecture.md``: x east, y north, yaw counter-clockwise from +x in
radians, wrapped to ``(-pi, pi]``; speeds in m/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from town_gym.angles import wrap_angle

_KMH = 3.6  # (km/h) / (m/s)

LOW_SPEED_SLIP = 3.0
"""Slip regularisation speed, m/s (10.8 km/h): a tyre's slip ``tan(alpha)`` is its lateral
velocity over ``max(|longitudinal velocity|, LOW_SPEED_SLIP)``. Below it the tyres act as stiff
dampers that hold the car on the kinematic bicycle's path while the needed force stays within
friction."""

SUBSTEP = 0.0125
"""Longest integration substep, s (4 per 0.05 s control step; 0.025 and 0.1 s steps use the same
substep, so their trajectories agree)."""

GOVERNOR_BAND = 0.5
"""The drive force fades to zero over this many m/s below ``EgoParams.max_speed``."""


_CARLA_STEERING_CURVE = ((0.0, 1.0), (20.0, 0.9), (60.0, 0.8), (120.0, 0.7))


@dataclass(frozen=True)
class EgoParams:
    """Physical parameters of the ego car (defaults: a rear-wheel-drive Tesla Model 3).

    Sources and estimates of every default are tabulated in ``docs/dynamics.md``.

    Attributes:
        length: bounding-box length, m (Model 3: 4.72 m).
        width: bounding-box width, m (Model 3: 2.09 m including the mirrors, 1.85 m without);
            the collision box uses it.
        wheelbase: distance between the axles ``L``, m (Model 3: 2.875 m).
        rear_axle_to_center: distance ``l_r`` from the rear axle forward to the bounding-box
            centre, which is also the centre of mass, m (rear overhang about 0.98 m, so
            4.72 / 2 - 0.98 = 1.38 m; this puts 48 % of the static weight on the front axle,
            close to the 47/53 split usually quoted for the rear-wheel-drive Model 3).
        max_steer_angle: front-wheel angle at steer = 1 and standstill, rad. 70 deg (1.2217 rad),
            the front-wheel ``max_steer_angle`` of CARLA's vehicles. The action table uses at most
            steer = 0.5, i.e. 35 deg at standstill (34.1 deg at 5 km/h), which gives the Model 3's
            turning circle of about 11.6 m kerb to kerb.
        steering_curve: CARLA's (Unreal Engine 4's) steering curve: ``(forward speed in km/h,
            fraction of max_steer_angle)`` points, linear in between and constant past the
            ends. Default: UE4's ``(0, 1.0), (20, 0.9), (60, 0.8), (120, 0.7)``.
        steer_rise_rate: rate at which the wheel angle moves away from centre, in units of
            ``max_steer_angle`` per second, 1/s (UE4's ``SteeringInputRate.RiseRate`` 2.5:
            175 deg/s at the wheels).
        steer_fall_rate: rate at which it moves back towards centre, 1/s (UE4's ``FallRate``
            5.0: 350 deg/s).
        mass: vehicle mass with driver, kg (CARLA's Model 3: 1845 kg).
        yaw_inertia: yaw moment of inertia about the centre of mass ``I_z``, kg m^2. Estimated
            as 0.85 m l_f l_r = 3235 kg m^2 (measured cars lie between 0.7 and 1.0 m l_f l_r;
            the Model 3 carries battery and motor between the axles).
        front_cornering_stiffness: front-axle cornering stiffness per newton of axle load, 1/rad
            (16: 139 kN/rad for the axle's 8.69 kN; the range of published single-track
            parameter sets for sedans is 16-21).
        rear_cornering_stiffness: the same for the rear axle, 1/rad (20: 188 kN/rad). With the
            front value this gives an understeer gradient of 0.72 deg/g.
        friction: tyre-road friction coefficient ``mu``, dimensionless (1.0, dry asphalt).
        max_drive_force: traction-limited drive force at full throttle and low speed, N
            (8500 N gives about 4.6 m/s^2 from rest, 0-100 km/h in about 6.5 s).
        max_power: drive power at full throttle, W (200 kW); above ``max_power / max_drive_force``
            (23.5 m/s) the drive force is power-limited.
        max_speed: electronically limited top speed, m/s (62.5 m/s = 225 km/h, Tesla's published
            figure for the rear-wheel-drive Model 3, whose powertrain this is; without the limiter
            this drag and power reach 287 km/h). The drive force fades to zero over the last
            ``GOVERNOR_BAND`` below it.
        drag_coefficient: aerodynamic drag ``0.5 * rho * C_d * A``, N / (m/s)^2
            (rho 1.225 kg/m^3, C_d 0.23, A 2.22 m^2: 0.313).
        rolling_resistance: rolling-resistance coefficient ``c_rr``, dimensionless (0.011).
        gravity: gravitational acceleration, m/s^2.
        max_brake_decel: deceleration at full brake, m/s^2 (8.0, a dry-road emergency stop);
            split over the axles by static load.
    """

    length: float = 4.72
    width: float = 2.09
    wheelbase: float = 2.875
    rear_axle_to_center: float = 1.38
    max_steer_angle: float = math.radians(70.0)
    steering_curve: tuple[tuple[float, float], ...] = _CARLA_STEERING_CURVE
    steer_rise_rate: float = 2.5
    steer_fall_rate: float = 5.0
    mass: float = 1845.0
    yaw_inertia: float = 3235.0
    front_cornering_stiffness: float = 16.0
    rear_cornering_stiffness: float = 20.0
    friction: float = 1.0
    max_drive_force: float = 8500.0
    max_power: float = 200_000.0
    max_speed: float = 62.5
    drag_coefficient: float = 0.313
    rolling_resistance: float = 0.011
    gravity: float = 9.81
    max_brake_decel: float = 8.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "steering_curve", _check_curve(self.steering_curve))
        for f in fields(self):
            if f.name == "steering_curve":
                continue
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"EgoParams.{f.name} must be a finite number, got {value!r}")
        positive = ("length", "width", "wheelbase", "max_steer_angle", "steer_rise_rate", "steer_fall_rate",
                    "mass", "yaw_inertia", "front_cornering_stiffness", "rear_cornering_stiffness",
                    "friction", "max_drive_force", "max_power", "max_brake_decel", "gravity")
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise ValueError(f"EgoParams.{name} must be > 0, got {getattr(self, name)!r}")
        if not 0.0 < self.rear_axle_to_center < self.wheelbase:
            raise ValueError("EgoParams.rear_axle_to_center must lie strictly between 0 and wheelbase")
        if self.max_steer_angle >= math.pi / 2:
            raise ValueError("EgoParams.max_steer_angle must be below pi/2 rad (90 deg)")
        if self.drag_coefficient < 0.0 or self.rolling_resistance < 0.0:
            raise ValueError("EgoParams.drag_coefficient and rolling_resistance must be >= 0")
        if self.max_speed <= GOVERNOR_BAND:
            raise ValueError(f"EgoParams.max_speed must be > {GOVERNOR_BAND} m/s, got {self.max_speed!r}")
        # not a field: derived constants are neither parameters nor part of equality or repr
        object.__setattr__(self, "_derived", self._derive())

    def _derive(self) -> tuple:
        """Constants of the step, computed once (the hot loop reads them as one tuple)."""
        m, g, big_l = self.mass, self.gravity, self.wheelbase
        l_r = self.rear_axle_to_center
        l_f = big_l - l_r
        fz_f = m * g * l_r / big_l  # static axle loads, N
        fz_r = m * g * l_f / big_l
        c_f = self.front_cornering_stiffness * fz_f  # axle cornering stiffnesses, N/rad
        c_r = self.rear_cornering_stiffness * fz_r
        # The substep keeps explicit Euler well inside its stability region where the tyres are
        # stiffest: the lateral modes decay at up to max(...) / LOW_SPEED_SLIP 1/s.
        stiff = max((c_f + c_r) / m, (l_f * l_f * c_f + l_r * l_r * c_r) / self.yaw_inertia) / LOW_SPEED_SLIP
        substep = min(SUBSTEP, 1.0 / stiff)
        share_f = fz_f / (m * g)  # brake share of the front axle (by static load)
        return (l_f, l_r, fz_f, fz_r, self.friction * fz_f, self.friction * fz_r, c_f, c_r, substep,
                share_f)


def _check_curve(curve: object) -> tuple[tuple[float, float], ...]:
    """Validate a steering curve (a list or tuple of ``(km/h, fraction)`` pairs) and freeze it."""
    msg = ("EgoParams.steering_curve must be a list of (speed km/h, fraction) pairs with strictly "
           "increasing speeds from 0 and fractions in (0, 1]")
    try:
        points = tuple((float(s), float(f)) for s, f in curve)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise ValueError(f"{msg}, got {curve!r}") from None
    if not points or points[0][0] != 0.0:
        raise ValueError(f"{msg}, got {curve!r}")
    for k, (s, f) in enumerate(points):
        if not (math.isfinite(s) and 0.0 < f <= 1.0) or (k and s <= points[k - 1][0]):
            raise ValueError(f"{msg}, got {curve!r}")
    return points


@dataclass(frozen=True, slots=True)
class EgoState:
    """State of a car (the ego, or another vehicle when traffic is on).

    Attributes:
        x: bounding-box centre (the centre of mass), east, m.
        y: bounding-box centre, north, m.
        yaw: heading of the car body, rad, counter-clockwise from +x, in ``(-pi, pi]``.
        speed: speed of the centre, m/s, never negative.
        length: bounding-box length, m.
        width: bounding-box width, m.
        steer_angle: front-wheel angle at the end of the last step, rad (positive left).
        slip: side-slip angle of the centre's velocity relative to the body, rad, in
            ``(-pi, pi]`` (0 at rest).
        acceleration: rate of change of the speed during the last step, m/s^2.
        yaw_rate: yaw rate of the body, rad/s (counter-clockwise positive).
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
    yaw_rate: float = 0.0
    _corners: tuple = field(default=(), repr=False, compare=False)

    @property
    def velocity_heading(self) -> float:
        """Direction of the centre's velocity, rad (yaw plus side-slip, not wrapped)."""
        return self.yaw + self.slip

    @property
    def vx(self) -> float:
        """World-frame velocity east, m/s."""
        return self.speed * math.cos(self.yaw + self.slip)

    @property
    def vy(self) -> float:
        """World-frame velocity north, m/s."""
        return self.speed * math.sin(self.yaw + self.slip)

    @property
    def v_long(self) -> float:
        """Body-frame forward velocity, m/s."""
        return self.speed * math.cos(self.slip)

    @property
    def v_lat(self) -> float:
        """Body-frame lateral velocity, m/s (positive left)."""
        return self.speed * math.sin(self.slip)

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
    """An ego state at rest (or driving straight ahead at ``speed``) with the car's dimensions.

    Args:
        params: the car's parameters.
        x: centre east, m.
        y: centre north, m.
        yaw: heading, rad.
        speed: initial forward speed, m/s (>= 0), no slip, no yaw rate, wheels straight.

    Returns:
        The state.
    """
    if not speed >= 0.0 or not math.isfinite(speed):
        raise ValueError(f"speed must be a finite number >= 0 (there is no reverse), got {speed}")
    return EgoState(float(x), float(y), wrap_angle(float(yaw)), float(speed), params.length, params.width)


def steering_fraction(params: EgoParams, forward_speed: float) -> float:
    """The steering curve: fraction of ``max_steer_angle`` available at a forward speed.

    Args:
        params: the car's parameters.
        forward_speed: body-frame forward speed, m/s (its magnitude is used).

    Returns:
        The fraction in ``(0, 1]``, linear in km/h between the curve's points.
    """
    kmh = abs(forward_speed) * _KMH
    curve = params.steering_curve
    s0, f0 = curve[0]
    for s1, f1 in curve[1:]:
        if kmh < s1:
            return f0 + (f1 - f0) * (kmh - s0) / (s1 - s0)
        s0, f0 = s1, f1
    return f0


def drive_force(params: EgoParams, speed: float, throttle: float) -> float:
    """Drive force of the powertrain at the rear wheels, N, before the friction limit.

    ``throttle * min(max_drive_force, max_power / speed)``, faded to zero over the last
    ``GOVERNOR_BAND`` m/s below ``max_speed`` (the electronic speed limiter).

    Args:
        params: the car's parameters.
        speed: current speed, m/s (>= 0).
        throttle: throttle in ``[0, 1]``.
    """
    if throttle <= 0.0:
        return 0.0
    f = params.max_drive_force
    if speed * f > params.max_power:
        f = params.max_power / speed
    over = speed - (params.max_speed - GOVERNOR_BAND)
    if over > 0.0:
        f *= max(0.0, 1.0 - over / GOVERNOR_BAND)
    return throttle * f


def understeer_gradient(params: EgoParams) -> float:
    """The single-track model's understeer gradient ``K``, rad of wheel angle per m/s^2.

    In a steady turn of radius ``R`` at lateral acceleration ``a_y`` below the friction limit,
    the wheel angle is ``L / R + K a_y``; ``K = (1 / c_f - 1 / c_r) / g`` with ``c_f, c_r`` the
    cornering stiffnesses per newton of axle load (0.0013 rad per m/s^2, 0.72 deg/g, for the
    defaults: mild understeer).
    """
    return (1.0 / params.front_cornering_stiffness - 1.0 / params.rear_cornering_stiffness) / params.gravity


def longitudinal_acceleration(params: EgoParams, speed: float, throttle: float, brake: float) -> float:
    """Net acceleration, m/s^2, when driving straight at ``speed`` (before the clamp at zero).

    Args:
        params: the car's parameters.
        speed: current speed, m/s (>= 0).
        throttle: throttle in ``[0, 1]``.
        brake: brake magnitude in ``[0, 1]``.

    Returns:
        The sum of the axles' tyre forces (drive on the rear axle, brake split by static load,
        rolling resistance, each axle capped at its ``mu F_z``) minus the drag, over the mass;
        at rest the resistances are zero and only a drive force above the brake force moves the
        car.
    """
    _, _, fz_f, fz_r, mu_f, mu_r, _, _, _, share_f = params._derived
    f_brake = brake * params.mass * params.max_brake_decel
    drive = drive_force(params, speed, throttle)
    if speed > 0.0:
        crr = params.rolling_resistance
        fx_f = -(share_f * f_brake + crr * fz_f)
        fx_r = drive - ((1.0 - share_f) * f_brake + crr * fz_r)
    else:
        fx_f = 0.0
        fx_r = max(0.0, drive - f_brake)
    fx_f = max(-mu_f, fx_f)
    fx_r = max(-mu_r, min(mu_r, fx_r))
    return (fx_f + fx_r - params.drag_coefficient * speed * speed) / params.mass


def _fiala(stiffness: float, f_max: float, v_lat: float, v_long: float) -> float:
    """Fiala brush-tyre lateral force, N, for the wheel-frame contact velocity ``(v_long, v_lat)``.

    Args:
        stiffness: axle cornering stiffness ``C``, N/rad.
        f_max: peak lateral force left inside the friction circle, N (>= 0).
        v_lat: lateral velocity of the contact patch in the wheel frame, m/s.
        v_long: its longitudinal velocity, m/s.

    Returns:
        The force opposing ``v_lat``: cubic in ``z = tan(alpha) = v_lat / |v_long|`` up to full
        sliding at ``|z| = 3 f_max / C``, then ``f_max``. Never divides by zero (a wheel that
        slides sideways without rolling is saturated).
    """
    au = abs(v_long)
    if au < LOW_SPEED_SLIP:
        au = LOW_SPEED_SLIP
    if abs(v_lat) * stiffness >= 3.0 * f_max * au:
        if v_lat > 0.0:
            return -f_max
        return f_max if v_lat < 0.0 else 0.0
    z = v_lat / au
    k = stiffness * z / f_max  # |k| < 3
    return -stiffness * z * (1.0 - abs(k) / 3.0 + k * k / 27.0)


def step(
    params: EgoParams, state: EgoState, steer: float, throttle: float, brake: float, dt: float
) -> EgoState:
    """Advance the car by one control step (see the module docstring for the model).

    Args:
        params: the car's parameters.
        state: the current state.
        steer: steering command in ``[-1, 1]`` (positive left), clipped to that range.
        throttle: throttle in ``[0, 1]``, clipped.
        brake: brake magnitude in ``[0, 1]``, clipped.
        dt: step length, s (> 0); integrated in equal substeps of at most ``SUBSTEP``.

    Returns:
        The next state.

    Raises:
        ValueError: if a command is NaN or ``dt`` is not a positive finite number.
    """
    steer = -1.0 if steer < -1.0 else (1.0 if steer > 1.0 else steer)
    throttle = 0.0 if throttle < 0.0 else (1.0 if throttle > 1.0 else throttle)
    brake = 0.0 if brake < 0.0 else (1.0 if brake > 1.0 else brake)
    if steer != steer or throttle != throttle or brake != brake:
        raise ValueError(f"steer, throttle and brake must be numbers, got {(steer, throttle, brake)}")
    if not 0.0 < dt < math.inf:
        raise ValueError(f"dt must be a positive finite step length in s, got {dt!r}")
    l_f, l_r, fz_f, fz_r, mu_f, mu_r, c_f, c_r, h_max, share_f = params._derived
    m_inv = 1.0 / params.mass
    iz_inv = 1.0 / params.yaw_inertia
    c_d = params.drag_coefficient
    crr_f = params.rolling_resistance * fz_f
    crr_r = params.rolling_resistance * fz_r
    f_brake = brake * params.mass * params.max_brake_decel
    brake_f = share_f * f_brake
    brake_r = f_brake - brake_f

    v0 = state.speed
    u = v0 * math.cos(state.slip)
    w = v0 * math.sin(state.slip)
    r = state.yaw_rate
    psi = state.yaw
    x = state.x
    y = state.y
    delta = state.steer_angle

    n = math.ceil(dt / h_max - 1e-9)
    h = dt / n
    target = steer * params.max_steer_angle * steering_fraction(params, u)
    rise = params.steer_rise_rate * params.max_steer_angle * h
    stick = params.friction * params.gravity * h  # sideways speed friction removes in a substep
    fall = params.steer_fall_rate * params.max_steer_angle * h
    cd = math.cos(delta)
    sd = math.sin(delta)
    for _ in range(n):
        if delta != target:  # steering actuator: rate-limited towards the target
            d = target - delta
            lim = fall if delta * d < 0.0 else rise
            delta += lim if d > lim else (-lim if d < -lim else d)
            cd = math.cos(delta)
            sd = math.sin(delta)
        v = math.sqrt(u * u + w * w)
        # longitudinal tyre forces (wheel frame), capped at each axle's friction limit
        drive = drive_force(params, v, throttle) if throttle > 0.0 else 0.0
        if u > 0.0:
            fx_f = -(brake_f + crr_f)
            fx_r = drive - brake_r - crr_r
        elif u < 0.0:  # sliding backwards after a spin: brakes and rolling resist that motion
            fx_f = brake_f + crr_f
            fx_r = drive + brake_r + crr_r
        else:  # at rest the brakes hold up to their force, the resistances are static
            fx_f = 0.0
            fx_r = drive - f_brake if drive > f_brake else 0.0
        fx_f = mu_f if fx_f > mu_f else (-mu_f if fx_f < -mu_f else fx_f)
        fx_r = mu_r if fx_r > mu_r else (-mu_r if fx_r < -mu_r else fx_r)
        # lateral tyre forces: Fiala inside what the friction circle leaves
        wf = w + l_f * r  # front-axle velocity in the body frame is (u, wf)
        fy_f = _fiala(c_f, math.sqrt(mu_f * mu_f - fx_f * fx_f), wf * cd - u * sd, u * cd + wf * sd)
        fy_r = _fiala(c_r, math.sqrt(mu_r * mu_r - fx_r * fx_r), w - l_r * r, u)
        fyf_body = fx_f * sd + fy_f * cd
        drag = c_d * v
        du = (fx_f * cd - fy_f * sd + fx_r - drag * u) * m_inv + w * r
        u1 = u + h * du
        if u1 * u < 0.0 or (u == 0.0 and u1 < 0.0):
            # Tyre forces are friction: they stop the wheels but never reverse them. Only the
            # inertial term of a spinning car (w r) and the drive can carry it through zero.
            free = u + h * (w * r + min(drive, mu_r) * m_inv)
            u1 = free if free * u < 0.0 or (u == 0.0 and free < 0.0) else 0.0
        w1 = w + h * ((fyf_body + fy_r - drag * w) * m_inv - u * r)
        r1 = r + h * (l_f * fyf_body - l_r * fy_r) * iz_inv
        if u1 == 0.0 and abs(w1) + l_f * abs(r1) <= stick:
            w1 = r1 = 0.0  # stopped, and static friction can hold the rest of the motion
        psi1 = psi + 0.5 * h * (r + r1)
        mid = 0.5 * (psi + psi1)
        um = 0.5 * (u + u1)
        wm = 0.5 * (w + w1)
        c = math.cos(mid)
        s = math.sin(mid)
        x += h * (um * c - wm * s)
        y += h * (um * s + wm * c)
        u, w, r, psi = u1, w1, r1, psi1
    v1 = math.sqrt(u * u + w * w)
    slip = math.atan2(w, u) if v1 > 0.0 else 0.0
    return EgoState(x, y, wrap_angle(psi), v1, state.length, state.width, delta, slip, (v1 - v0) / dt, r)
