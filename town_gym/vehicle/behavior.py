"""How a car drives behind another: the IDM car-following law and the stop margin at a junction.

One law for every car that follows: the traffic's vehicles (:mod:`town_gym.road_users.traffic`,
which writes the same arithmetic out in its step) and the privileged route follower
(:mod:`town_gym.vehicle.follower`, which caps its speed by it). The constants are highway-env's
(``IDMVehicle``, read from its class: one owner) except the jam distance :data:`JAM_GAP`.
"""

from __future__ import annotations

import math

from highway_env.vehicle.behavior import IDMVehicle

IDM_ACCEL = IDMVehicle.COMFORT_ACC_MAX
"""IDM maximum (comfortable) acceleration, m/s^2 (highway-env: 3)."""
IDM_DECEL = -IDMVehicle.COMFORT_ACC_MIN
"""IDM comfortable deceleration ``b``, m/s^2 (highway-env: 5)."""
IDM_TIME_GAP = IDMVehicle.TIME_WANTED
"""IDM desired time gap, s (highway-env: 1.5)."""
IDM_DELTA = IDMVehicle.DELTA
"""IDM exponent of the free-road term (highway-env: 4)."""
JAM_GAP = 2.0
"""IDM jam distance between bumpers, m (town traffic; highway-env's is 5 m plus a car length)."""
STOP_MARGIN = 3.0
"""A car waiting for its junction passage stops with its front this far before the lane's end, m
(behind the crosswalk 2 m before it, :data:`town_gym.road_users.pedestrians.CROSSWALK_SETBACK`)."""
IDM_BRAKE_TERM = 2.0 * math.sqrt(IDM_ACCEL * IDM_DECEL)
"""IDM's ``2 sqrt(a b)``, m/s^2."""


def idm_acceleration(v: float, v_des: float, gap: float, v_lead: float) -> float:
    """IDM acceleration, m/s^2, with a leader ``gap`` m ahead (bumper to bumper) at ``v_lead`` m/s."""
    a = IDM_ACCEL * (1.0 - (v / v_des) ** IDM_DELTA) if v_des > 0.1 else -IDM_ACCEL
    if gap < math.inf:
        star = JAM_GAP + v * IDM_TIME_GAP + v * (v - v_lead) / IDM_BRAKE_TERM
        g = max(gap, 0.05)
        if star > 0.0:
            a -= IDM_ACCEL * (star / g) ** 2
    return a
