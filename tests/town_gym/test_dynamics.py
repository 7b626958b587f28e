"""The ego's dynamics: friction limit, steering, powertrain, and the guarantees the env relies on."""

import math
import random

import numpy as np
import pytest

from town_gym.angles import wrap_angle
from town_gym.vehicle.actions import ACTION_TABLE
from town_gym.vehicle.dynamics import (
    SUBSTEP,
    EgoParams,
    EgoState,
    drive_force,
    initial_state,
    longitudinal_acceleration,
    steering_fraction,
    step,
)

P = EgoParams()
DT = 0.05
G = P.gravity
# Model 3 front track 1.58 m plus half a 235 mm tyre: the outer front tyre's edge from the centre line.
KERB_OFFSET = 0.79 + 0.1175


def drive(state, controls, dt=DT, params=P):
    """Apply a sequence of (steer, throttle, brake); return the visited states, the start included."""
    states = [state]
    for c in controls:
        state = step(params, state, *c, dt)
        states.append(state)
    return states


def lateral_accelerations(states, dt=DT):
    """Acceleration across the path at every inner sample, m/s^2, from the positions alone.

    Second differences give the acceleration, central differences the velocity; the lateral part
    is the component normal to the velocity (well defined even where the path has a cusp).
    """
    p = np.array([(s.x, s.y) for s in states])
    acc = (p[2:] - 2.0 * p[1:-1] + p[:-2]) / dt**2
    vel = (p[2:] - p[:-2]) / (2.0 * dt)
    speed = np.hypot(vel[:, 0], vel[:, 1])
    cross = np.abs(acc[:, 0] * vel[:, 1] - acc[:, 1] * vel[:, 0])
    return np.where(speed > 1e-6, cross / np.maximum(speed, 1e-6), 0.0)


def fit_circle(states):
    """Least-squares circle through the states' positions: (radius, centre x, centre y)."""
    p = np.array([(s.x, s.y) for s in states])
    a = np.c_[2.0 * p, np.ones(len(p))]
    cx, cy, c = np.linalg.lstsq(a, (p**2).sum(1), rcond=None)[0]
    return math.sqrt(c + cx * cx + cy * cy), cx, cy


def hold_speed(state, steer, v_target, n, params=P):
    """Drive ``n`` steps at ``steer`` with a proportional speed controller; return the states."""
    states = [state]
    for _ in range(n):
        e = v_target - state.speed
        throttle, brake = min(1.0, max(0.0, 0.05 + 0.5 * e)), min(1.0, max(0.0, -0.5 * e))
        state = step(params, state, steer, throttle, brake, DT)
        states.append(state)
    return states


# ---- the friction limit ---------------------------------------------------------------------

SWEEP_SPEEDS = (0.0, 3.0, 8.0, 15.0, 25.0, 40.0, 60.0)


def test_no_constant_action_exceeds_the_friction_limit_at_any_speed():
    """All 147 actions held for 6 s from rest up to 216 km/h (step steer at speed included)."""
    worst = 0.0
    for v0 in SWEEP_SPEEDS:
        for control in ACTION_TABLE:
            states = drive(initial_state(P, 0.0, 0.0, 0.0, v0), [tuple(control)] * 120)
            worst = max(worst, float(lateral_accelerations(states).max()))
    assert worst <= 1.05 * P.friction * G, worst
    assert worst >= 0.9 * P.friction * G  # the sweep does reach the limit: the bound is the tyres'


def test_switching_actions_never_exceed_the_friction_limit():
    """Random action sequences (held 1 to 20 steps), including full-lock reversals at speed."""
    rng = random.Random(0)
    worst = 0.0
    for _ in range(60):
        hold = rng.choice((1, 2, 5, 10, 20))
        state = initial_state(P, 0.0, 0.0, 0.0, rng.choice(SWEEP_SPEEDS))
        controls = []
        for k in range(200):
            if k % hold == 0:
                control = tuple(ACTION_TABLE[rng.randrange(len(ACTION_TABLE))])
            controls.append(control)
        worst = max(worst, float(lateral_accelerations(drive(state, controls)).max()))
    for v0 in (10.0, 25.0, 40.0):  # slalom: full lock left and right every 0.5 s
        controls = [((0.5 if (k // 10) % 2 else -0.5), 0.3, 0.0) for k in range(160)]
        worst = max(worst, float(lateral_accelerations(drive(initial_state(P, 0, 0, 0, v0), controls)).max()))
    assert worst <= 1.05 * P.friction * G, worst


def test_the_limit_follows_the_friction_coefficient():
    wet = EgoParams(friction=0.5)
    worst = 0.0
    for v0 in (5.0, 15.0, 30.0):
        for steer in (-0.5, 0.1, 0.25):
            for throttle, brake in ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0)):
                states = drive(initial_state(wet, 0, 0, 0, v0), [(steer, throttle, brake)] * 100, params=wet)
                worst = max(worst, float(lateral_accelerations(states).max()))
    assert 0.4 * G <= worst <= 1.05 * 0.5 * G, worst
    # and the brakes cannot beat the grip either: 0.5 g at most
    states = drive(initial_state(wet, 0, 0, 0, 20.0), [(0.0, 0.0, 1.0)] * 3, params=wet)
    assert (20.0 - states[-1].speed) / (3 * DT) <= 1.02 * 0.5 * G


@pytest.mark.parametrize("v0,steer", [(15.0, 0.25), (25.0, 0.1), (25.0, 0.5), (30.0, 0.25)])
def test_too_fast_into_a_curve_runs_wide_or_spins(v0, steer):
    """Coasting into a curve that would take over 2 g on a rail: the path is wider than the wheels point."""
    states = drive(initial_state(P, 0.0, 0.0, 0.0, v0), [(steer, 0.0, 0.0)] * 40)
    later = states[5:]  # the wheels have reached their angle (0.2 s at most)
    # kinematic radius of the centre at the wheel angle actually applied
    r_kin = min(math.hypot(P.rear_axle_to_center, P.wheelbase / math.tan(abs(s.steer_angle))) for s in later)
    assert later[0].speed**2 / r_kin > 2.0 * P.friction * G
    a_lat = lateral_accelerations(later)
    speed = np.array([s.speed for s in later[1:-1]])
    path_radius = speed**2 / np.maximum(a_lat, 1e-9)
    spun = max(abs(s.slip) for s in later) > math.radians(30.0)
    assert spun or (path_radius.min() > 1.2 * r_kin and np.median(path_radius[:20]) > 1.5 * r_kin), (
        path_radius.min(), r_kin)


def test_full_throttle_in_a_curve_spins_the_rear_wheel_drive_car():
    """Power oversteer: the drive force eats the rear tyres' lateral grip (there is no stability control)."""
    states = drive(initial_state(P, 0.0, 0.0, 0.0, 15.0), [(0.25, 1.0, 0.0)] * 60)
    assert max(abs(s.slip) for s in states) > math.radians(90.0)
    assert lateral_accelerations(states).max() <= 1.05 * P.friction * G


def test_action_145_no_longer_circles_at_287_kmh():
    """The kinematic model's exploit: steer 0.5, throttle 0.9 held from rest for 2,000 steps."""
    states = drive(initial_state(P, 0.0, 0.0, 0.0), [(0.5, 0.9, 0.0)] * 2000)
    assert max(s.speed for s in states) * 3.6 < 40.0
    assert lateral_accelerations(states).max() <= 1.05 * P.friction * G


# ---- low speed: the kinematic limit ----------------------------------------------------------

@pytest.mark.parametrize("speed", [1.0, 1.4])
def test_walking_speed_full_table_steer_gives_the_model3_turning_circle(speed):
    states = hold_speed(initial_state(P, 0.0, 0.0, 0.0, speed), 0.5, speed, 800)
    radius, _, cy = fit_circle(states[400:])
    delta = states[-1].steer_angle
    assert math.degrees(delta) == pytest.approx(35.0 * steering_fraction(P, speed), abs=0.05)
    # the kinematic bicycle about the centre of mass
    r_kin = math.hypot(P.rear_axle_to_center, P.wheelbase / math.tan(delta))
    assert radius == pytest.approx(r_kin, rel=0.01)
    assert cy > 0.0  # positive steer turns left
    rear_axle_radius = math.sqrt(radius**2 - P.rear_axle_to_center**2)
    kerb_to_kerb = 2.0 * math.hypot(P.wheelbase, rear_axle_radius + KERB_OFFSET)
    assert kerb_to_kerb == pytest.approx(11.6, abs=0.3)


def test_low_speed_turn_matches_the_kinematic_bicycle_at_every_table_steer():
    for steer in (0.1, 0.25, -0.25):
        states = hold_speed(initial_state(P, 0.0, 0.0, 0.0, 1.2), steer, 1.2, 800)
        radius, _, _ = fit_circle(states[400:])
        delta = abs(states[-1].steer_angle)
        r_kin = math.hypot(P.rear_axle_to_center, P.wheelbase / math.tan(delta))
        assert radius == pytest.approx(r_kin, rel=0.01)


# ---- steering --------------------------------------------------------------------------------

def test_steering_curve_is_carlas_in_kmh():
    for kmh, fraction in ((0, 1.0), (10, 0.95), (20, 0.9), (40, 0.85), (60, 0.8), (120, 0.7), (250, 0.7)):
        assert steering_fraction(P, kmh / 3.6) == pytest.approx(fraction)
    assert steering_fraction(P, -20 / 3.6) == pytest.approx(0.9)  # by magnitude


def test_wheel_angle_follows_the_curve_and_the_rate_limits():
    rest = initial_state(P, 0.0, 0.0, 0.0)
    # away from centre at 2.5 x 70 deg/s: steer 0.5 (35 deg) takes 0.2 s, at rest too
    states = drive(rest, [(0.5, 0.0, 0.0)] * 5)
    assert [round(math.degrees(s.steer_angle), 6) for s in states] == [0.0, 8.75, 17.5, 26.25, 35.0, 35.0]
    assert (states[-1].x, states[-1].y, states[-1].speed) == (0.0, 0.0, 0.0)
    # back to centre at twice that rate
    back = drive(states[-1], [(0.0, 0.0, 0.0)] * 3)
    assert [round(math.degrees(s.steer_angle), 6) for s in back] == [35.0, 17.5, 0.0, 0.0]
    # at 100 km/h the same command asks for 0.5 * 70 * 0.75 deg
    fast = drive(initial_state(P, 0.0, 0.0, 0.0, 100 / 3.6), [(0.5, 0.0, 0.0)] * 6)
    assert math.degrees(fast[-1].steer_angle) == pytest.approx(35.0 * steering_fraction(P, fast[-2].v_long))


# ---- powertrain and brakes -------------------------------------------------------------------

def test_zero_to_100_kmh_in_5_to_7_s():
    states = drive(initial_state(P, 0.0, 0.0, 0.0), [(0.0, 1.0, 0.0)] * 200)
    t = next(k for k, s in enumerate(states) if s.speed >= 100 / 3.6) * DT
    assert 5.0 <= t <= 7.0


def test_full_brake_from_50_kmh_stops_in_11_to_16_m():
    states = drive(initial_state(P, 0.0, 0.0, 0.0, 50 / 3.6), [(0.0, 0.0, 1.0)] * 60)
    assert states[-1].speed == 0.0
    assert 11.0 <= states[-1].x <= 16.0
    assert states[-1].y == pytest.approx(0.0, abs=1e-9)


def test_top_speed_is_limited_to_225_kmh():
    state = initial_state(P, 0.0, 0.0, 0.0, 55.0)
    top = 0.0
    for _ in range(1200):
        state = step(P, state, 0.0, 1.0, 0.0, DT)
        top = max(top, state.speed)
    assert 222.0 / 3.6 < top <= P.max_speed == 225 / 3.6
    assert drive_force(P, P.max_speed, 1.0) == 0.0


def test_drive_force_traction_then_power_limited():
    assert drive_force(P, 0.0, 1.0) == P.max_drive_force
    assert drive_force(P, 40.0, 1.0) == pytest.approx(P.max_power / 40.0)
    assert drive_force(P, 10.0, 0.5) == pytest.approx(0.5 * P.max_drive_force)
    a = longitudinal_acceleration(P, 40.0, 1.0, 0.0)
    expected = P.max_power / 40.0 - P.drag_coefficient * 1600.0 - P.rolling_resistance * P.mass * G
    assert a == pytest.approx(expected / P.mass)
    assert longitudinal_acceleration(P, 20.0, 0.0, 1.0) == pytest.approx(
        -P.max_brake_decel - (P.drag_coefficient * 400.0 + P.rolling_resistance * P.mass * G) / P.mass)


# ---- guarantees: no reverse, no NaN, determinism, substeps --------------------------------------

def test_braking_stops_without_reversing_and_holds():
    for steer in (0.0, 0.25, -0.5):
        states = drive(initial_state(P, 0.0, 0.0, 0.3, 8.0), [(steer, 0.0, 1.0)] * 60)
        assert all(s.v_long >= 0.0 for s in states)
        assert states[-1].speed == 0.0 and states[-1].yaw_rate == 0.0
        held = drive(states[-1], [(0.5, 0.0, 1.0), (-0.5, 0.0, 0.0), (0.0, 0.0, 0.3)] * 5)
        assert all((s.x, s.y, s.yaw, s.speed) == (held[0].x, held[0].y, held[0].yaw, 0.0) for s in held)


def test_brake_and_coast_actions_never_reverse_the_car():
    """Every coasting or braking action of the table, from any speed: the wheels never roll back."""
    for v0 in (0.5, 3.0, 10.0, 25.0):
        for control in ACTION_TABLE:
            if control[1] > 0.0:
                continue
            states = drive(initial_state(P, 0.0, 0.0, 0.0, v0), [tuple(control)] * 100)
            assert min(s.v_long for s in states) >= 0.0, (v0, control)


def test_coasting_from_rest_stays_at_rest():
    states = drive(initial_state(P, 1.0, 2.0, 0.0), [(0.0, 0.0, 0.0)] * 10 + [(0.5, 0.0, 0.0)] * 10)
    assert all((s.x, s.y, s.speed) == (1.0, 2.0, 0.0) for s in states)


def test_no_nan_at_absurd_inputs():
    rng = random.Random(3)
    absurd = (-math.inf, -1e300, -7.0, -1.0, 0.0, 0.3, 1.0, 7.0, 1e300, math.inf)
    starts = [initial_state(P, 0, 0, 0, v) for v in (0.0, 1e-12, 0.01, 100.0, 1e4)]
    starts += [EgoState(0.0, 0.0, 3.0, 20.0, P.length, P.width, 1.0, 3.0, 0.0, 30.0),  # sliding, spinning
               EgoState(0.0, 0.0, 0.0, 0.0, P.length, P.width, -1.2, 0.0, 0.0, -50.0)]  # spinning in place
    for start in starts:
        for dt in (1e-6, 0.05, 1.0):
            state = start
            for _ in range(40):
                state = step(P, state, rng.choice(absurd), rng.choice(absurd), rng.choice(absurd), dt)
                fields = (state.x, state.y, state.yaw, state.speed, state.steer_angle, state.slip,
                          state.acceleration, state.yaw_rate)
                assert all(math.isfinite(f) for f in fields), (start, dt, state)
                assert state.speed >= 0.0 and abs(state.steer_angle) <= P.max_steer_angle + 1e-12
    with pytest.raises(ValueError, match="steer, throttle and brake"):
        step(P, starts[0], math.nan, 0.0, 0.0, DT)
    for bad_dt in (0.0, -0.05, math.inf, math.nan):
        with pytest.raises(ValueError, match="dt"):
            step(P, starts[0], 0.0, 0.0, 0.0, bad_dt)


def test_identical_inputs_give_identical_states():
    rng = random.Random(7)
    controls = [tuple(ACTION_TABLE[rng.randrange(len(ACTION_TABLE))]) for _ in range(400)]
    a = drive(initial_state(P, 3.0, -2.0, 1.0, 12.0), controls)
    b = drive(initial_state(P, 3.0, -2.0, 1.0, 12.0), controls)
    assert a == b


def test_other_step_lengths_give_a_consistent_trajectory():
    # accelerate through a left curve, then brake through a right one: 30 m of driving
    phases = [((0.1, 0.6, 0.0), 1.6), ((-0.25, 0.0, 0.2), 1.6), ((0.0, 0.4, 0.0), 0.8)]

    def run(dt):
        state = initial_state(P, 0.0, 0.0, 0.0, 4.0)
        for control, seconds in phases:
            for _ in range(round(seconds / dt)):
                state = step(P, state, *control, dt)
        return state

    ref = run(0.05)
    assert ref.x > 20.0
    for dt in (0.1, 0.025):  # multiples of the substep: the same substeps, the same trajectory
        s = run(dt)
        assert math.hypot(s.x - ref.x, s.y - ref.y) < 0.02 and abs(s.yaw - ref.yaw) < 2e-3
    for dt in (0.02, 0.0125 / 3, 1 / 30):  # other substeps: the same trajectory to integration error
        s = run(dt)
        assert math.hypot(s.x - ref.x, s.y - ref.y) < 0.1 and abs(s.yaw - ref.yaw) < 0.01
        assert s.speed == pytest.approx(ref.speed, abs=0.05)
    assert SUBSTEP * 4 == DT


# ---- parameters and geometry ------------------------------------------------------------------

def test_defaults_are_a_model3():
    assert 4.7 <= P.length <= 4.9 and 2.0 <= P.width <= 2.2
    assert P.wheelbase == pytest.approx(2.875) and P.mass == 1845.0
    assert P.wheelbase < P.length  # the wheelbase, not the length, is the bicycle's base
    assert math.degrees(P.max_steer_angle) == pytest.approx(70.0)
    # 48 % of the static weight on the front axle
    assert P.rear_axle_to_center / P.wheelbase == pytest.approx(0.48, abs=0.005)


def test_params_validation():
    with pytest.raises(ValueError, match="wheelbase"):
        EgoParams(wheelbase=-1.0)
    with pytest.raises(ValueError, match="max_steer_angle"):
        EgoParams(max_steer_angle=2.0)
    with pytest.raises(ValueError, match="friction"):
        EgoParams(friction=0.0)
    with pytest.raises(ValueError, match="yaw_inertia"):
        EgoParams(yaw_inertia=math.nan)
    with pytest.raises(ValueError, match="steering_curve"):
        EgoParams(steering_curve=((10.0, 1.0), (5.0, 0.9)))
    with pytest.raises(ValueError, match="steering_curve"):
        EgoParams(steering_curve="fast")
    with pytest.raises(ValueError, match="reverse"):
        initial_state(P, 0, 0, 0, speed=-1.0)
    # a curve given as YAML lists (``--set env.ego=...``) is frozen into tuples
    curve = EgoParams(steering_curve=[[0, 1], [50, 0.5]]).steering_curve
    assert curve == ((0.0, 1.0), (50.0, 0.5))


def test_corners_order_and_box():
    s = EgoState(10.0, 5.0, 0.0, 0.0, 4.0, 2.0)
    assert s.corners() == ((12.0, 6.0), (12.0, 4.0), (8.0, 4.0), (8.0, 6.0))


@pytest.mark.parametrize("a,expected", [(0.0, 0.0), (math.pi, math.pi), (-math.pi, math.pi),
                                        (3 * math.pi, math.pi), (-0.5, -0.5), (2 * math.pi + 0.1, 0.1)])
def test_wrap_angle(a, expected):
    assert wrap_angle(a) == pytest.approx(expected)


def test_wrap_angle_stays_in_the_half_open_interval():
    # the interval's ends (-pi excluded, pi included) are where two conventions would differ
    for a in np.linspace(-50.0, 50.0, 20001).tolist() + [k * math.pi for k in range(-9, 10)]:
        assert -math.pi < wrap_angle(a) <= math.pi, a


def test_lane_kernels_wrap_like_the_python_helper():
    from town_gym.road.lane_index import _wrap_jit

    for a in np.linspace(-20.0, 20.0, 4001).tolist() + [math.pi, -math.pi, 3 * math.pi]:
        assert _wrap_jit(a) == wrap_angle(a)
