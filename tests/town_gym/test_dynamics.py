import math

import numpy as np
import pytest

from town_gym.dynamics import EgoParams, EgoState, initial_state, longitudinal_acceleration, step, wrap_angle

P = EgoParams()
DT = 0.05


def test_defaults_are_model3_sized():
    assert 4.7 <= P.length <= 4.9 and 2.0 <= P.width <= 2.2
    assert P.wheelbase == pytest.approx(2.875)
    assert P.wheelbase < P.length  # the wheelbase, not the length, is the bicycle's base


def test_braking_never_reverses():
    s = initial_state(P, 0.0, 0.0, 0.3, speed=3.0)
    for _ in range(100):
        s = step(P, s, 0.0, 0.0, 1.0, DT)
        assert s.speed >= 0.0
    assert s.speed == 0.0
    x, y = s.x, s.y
    s2 = step(P, s, 0.5, 0.0, 1.0, DT)
    assert (s2.x, s2.y, s2.speed) == (x, y, 0.0)


def test_coasting_from_rest_stays_at_rest():
    s = initial_state(P, 1.0, 2.0, 0.0)
    for _ in range(10):
        s = step(P, s, 0.0, 0.0, 0.0, DT)
    assert (s.x, s.y, s.speed) == (1.0, 2.0, 0.0)


def test_full_brake_deceleration():
    s = initial_state(P, 0.0, 0.0, 0.0, speed=20.0)
    s1 = step(P, s, 0.0, 0.0, 1.0, DT)
    # brake 8 m/s^2 plus drag and rolling resistance
    expected = 8.0 + (P.drag_coefficient * 400 + P.rolling_resistance * P.mass * P.gravity) / P.mass
    assert (20.0 - s1.speed) / DT == pytest.approx(expected)
    n = 0
    while s.speed > 0:
        s = step(P, s, 0.0, 0.0, 1.0, DT)
        n += 1
    assert n * DT <= 20.0 / 8.0 + DT


def test_drive_force_traction_then_power_limited():
    a0 = longitudinal_acceleration(P, 0.0, 1.0, 0.0)
    assert a0 == pytest.approx(P.max_drive_force / P.mass)
    v = 40.0
    a = longitudinal_acceleration(P, v, 1.0, 0.0)
    f = P.max_power / v - P.drag_coefficient * v * v - P.rolling_resistance * P.mass * P.gravity
    assert a == pytest.approx(f / P.mass)
    assert longitudinal_acceleration(P, 10.0, 0.5, 0.0) < longitudinal_acceleration(P, 10.0, 1.0, 0.0)


def test_zero_to_100_kmh_plausible():
    s = initial_state(P, 0.0, 0.0, 0.0)
    t = 0.0
    while s.speed < 100 / 3.6:
        s = step(P, s, 0.0, 1.0, 0.0, DT)
        t += DT
    assert 5.0 < t < 8.0


def test_straight_line_motion_along_heading():
    s = initial_state(P, 0.0, 0.0, math.pi / 2, speed=10.0)
    s1 = step(P, s, 0.0, 0.0, 0.0, DT)
    assert s1.x == pytest.approx(0.0, abs=1e-12)
    assert s1.y == pytest.approx(0.5 * (10.0 + s1.speed) * DT)
    assert s1.yaw == pytest.approx(math.pi / 2)


def test_turning_radius_uses_wheelbase():
    steer = 0.25
    delta = steer * P.max_steer_angle
    beta = math.atan(P.rear_axle_to_center * math.tan(delta) / P.wheelbase)
    radius = P.wheelbase / (math.tan(delta) * math.cos(beta))
    s = initial_state(P, 0.0, 0.0, 0.0, speed=5.0)
    pts = []
    for _ in range(400):
        a = longitudinal_acceleration(P, s.speed, 0.0, 0.0)
        # hold the speed with the exact throttle that cancels the resistances
        thr = -a * P.mass / P.max_drive_force
        s = step(P, s, steer, thr, 0.0, DT)
        pts.append((s.x, s.y))
    pts = np.array(pts)
    # the centre of the circle lies to the left; fit it by least squares
    A = np.c_[2 * pts, np.ones(len(pts))]
    b = (pts**2).sum(1)
    cx, cy, c = np.linalg.lstsq(A, b, rcond=None)[0]
    r = math.sqrt(c + cx * cx + cy * cy)
    assert r == pytest.approx(radius, rel=1e-3)
    assert cy > 0  # positive steer turns left (counter-clockwise)
    assert s.steer_angle == pytest.approx(delta)


def test_controls_are_clipped():
    s = initial_state(P, 0.0, 0.0, 0.0, speed=5.0)
    assert step(P, s, 3.0, 2.0, 0.0, DT) == step(P, s, 1.0, 1.0, 0.0, DT)


def test_corners_order_and_box():
    s = EgoState(10.0, 5.0, 0.0, 0.0, 4.0, 2.0)
    assert s.corners() == ((12.0, 6.0), (12.0, 4.0), (8.0, 4.0), (8.0, 6.0))


@pytest.mark.parametrize("a,expected", [(0.0, 0.0), (math.pi, math.pi), (-math.pi, math.pi),
                                        (3 * math.pi, math.pi), (-0.5, -0.5), (2 * math.pi + 0.1, 0.1)])
def test_wrap_angle(a, expected):
    assert wrap_angle(a) == pytest.approx(expected)


def test_params_validation():
    with pytest.raises(ValueError, match="wheelbase"):
        EgoParams(wheelbase=-1.0)
    with pytest.raises(ValueError, match="max_steer_angle"):
        EgoParams(max_steer_angle=2.0)
    with pytest.raises(ValueError, match="reverse"):
        initial_state(P, 0, 0, 0, speed=-1.0)
