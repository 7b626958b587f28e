"""The privileged ``state`` observation: a 28-entry float32 vector of the route-relative pose.

By default (``EnvConfig.state_units="scaled"``) each entry is divided by a fixed scale of its own
(:data:`STATE_SCALES`: 10 m/s for speeds, 2 m for the lateral offset, 0.1 1/m for curvatures, the
preview distance for each preview point, 100 m for the distances to the goal), so that an episode's
values lie in about ``[-1, 1]`` (while driving the routes every entry but the curvatures stays
within 3; the curvatures reach 4 to 5 in the tight junction corners of CARLA's towns, radius 2 to
2.5 m, and 1 in the built-in towns) and an MLP can read them without a running
normaliser. ``state_units="raw"`` gives the paper's units (m, m/s, 1/m), as before scaling existed.

It reads the internal reference path (route-relative pose, the path's shape ahead, the distance to
the goal), which the paper's agents never see. It is meant for privileged baselines, the route
follower's checks and fast tests; the paper's agents use the camera
(:mod:`town_gym.views.camera.observation`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Protocol

import gymnasium as gym
import numpy as np

from town_gym.task.termination import low_speed_steps

if TYPE_CHECKING:  # pragma: no cover
    from town_gym.views.step_view import StepView


class StateSettings(Protocol):
    """What the ``state`` observation reads of the env's config (an ``EnvConfig``)."""

    @property
    def dt(self) -> float:
        """The step, s (the low-speed window's length in steps)."""
        ...

    @property
    def traffic_density(self) -> float:
        """Vehicles per km of lane (above 0: the neighbour fields are added)."""
        ...

    @property
    def pedestrians(self) -> float:
        """Walkers per km of sidewalk (above 0: the neighbour fields are added)."""
        ...

    @property
    def state_units(self) -> str:
        """``"scaled"`` (each entry over its :data:`STATE_SCALES` entry) or ``"raw"``."""
        ...


PREVIEW_DISTANCES: tuple[float, ...] = (5.0, 10.0, 20.0, 40.0)
"""Distances ahead along the reference path of the preview features, m."""
CURVATURE_DISTANCES: tuple[float, ...] = (0.0, 5.0, 10.0, 20.0)
"""Distances ahead along the reference path of the curvature features, m."""

# (name, low, high, unit / meaning); the vector follows this order.
STATE_FIELDS: tuple[tuple[str, float, float, str], ...] = (
    ("speed", 0.0, 100.0, "ego speed, m/s"),
    ("lateral_offset", -20.0, 20.0, "signed offset from the reference path, m, positive left"),
    ("sin_heading_error", -1.0, 1.0, "sin(yaw - path heading)"),
    ("cos_heading_error", -1.0, 1.0, "cos(yaw - path heading)"),
    ("v_par", -100.0, 100.0, "velocity along the path tangent, m/s"),
    ("v_perp", -100.0, 100.0, "velocity across the path tangent, m/s, positive left"),
    *((f"curvature_{int(d)}m", -1.0, 1.0, f"path curvature {d:g} m ahead, 1/m, positive left")
      for d in CURVATURE_DISTANCES),
    *(item for d in PREVIEW_DISTANCES for item in (
        (f"preview_x_{int(d)}m", -100.0, 100.0, f"path point {d:g} m ahead, ego frame forward, m"),
        (f"preview_y_{int(d)}m", -100.0, 100.0, f"path point {d:g} m ahead, ego frame left, m"))),
    ("left_edge", 0.0, 10.0, "distance from the ego centre to the lane's left edge, m (0 off-road)"),
    ("right_edge", 0.0, 10.0, "distance from the ego centre to the lane's right edge, m (0 off-road)"),
    ("off_road", 0.0, 1.0, "1 when the ego centre is on no lane"),
    ("wrong_lane", 0.0, 1.0, "1 when on no lane within 90 deg of the heading"),
    ("remaining", -50.0, 1000.0, "goal arc length minus progress, m"),
    ("goal_distance", 0.0, 2000.0, "straight-line distance to the goal, m"),
    ("last_steer", -1.0, 1.0, "steer command of the last action"),
    ("last_throttle", 0.0, 1.0, "throttle of the last action"),
    ("last_brake", 0.0, 1.0, "brake of the last action"),
    ("slow_fraction", 0.0, 1.0, "consecutive low-speed steps / low_speed_steps(dt) (10 s), capped at 1"),
)
"""The ``state`` observation's fields: ``(name, low, high, meaning)``, in vector order, in raw units."""

STATE_UNITS: tuple[str, ...] = ("scaled", "raw")
"""Values of ``EnvConfig.state_units``."""

SPEED_SCALE = 10.0
"""m/s: speeds are divided by this in scaled units (about 1 at 36 km/h)."""
LATERAL_SCALE = 2.0
"""m: the lateral offset's scale (about a half lane width plus margin)."""
CURVATURE_SCALE = 0.1
"""1/m: curvatures are divided by this (1 is a 10 m radius)."""
EDGE_SCALE = 3.5
"""m: the lane-edge distances' scale (a lane width)."""
GOAL_SCALE = 100.0
"""m: the distances to the goal are divided by this (a route is 90 to 180 m long)."""

STATE_SCALES: tuple[float, ...] = (
    SPEED_SCALE, LATERAL_SCALE, 1.0, 1.0, SPEED_SCALE, SPEED_SCALE,
    *(CURVATURE_SCALE for _ in CURVATURE_DISTANCES),
    *(d for d in PREVIEW_DISTANCES for _ in range(2)),
    EDGE_SCALE, EDGE_SCALE, 1.0, 1.0, GOAL_SCALE, GOAL_SCALE, 1.0, 1.0, 1.0, 1.0,
)
"""Scaled units: entry ``i`` of the vector is its raw value divided by ``STATE_SCALES[i]`` (the
bounds too). A preview point ``d`` m ahead is divided by ``d``: on a straight path it reads (1, 0)."""

NEIGHBOURS = 6
"""Road users (vehicles and pedestrians) the state vector lists when traffic or pedestrians are on."""
NEIGHBOUR_RANGE = 50.0
"""Road users farther than this from the ego are not listed, m."""
NEIGHBOUR_FIELDS: tuple[tuple[str, float, float, str], ...] = tuple(
    item for k in range(NEIGHBOURS) for item in (
        (f"user{k}_present", 0.0, 1.0, f"1 when slot {k} holds a road user (nearest first), else all zeros"),
        (f"user{k}_x", -NEIGHBOUR_RANGE, NEIGHBOUR_RANGE, "its centre in the ego frame, forward, m"),
        (f"user{k}_y", -NEIGHBOUR_RANGE, NEIGHBOUR_RANGE, "its centre in the ego frame, left, m"),
        (f"user{k}_vx", -50.0, 50.0, "its velocity minus the ego's, ego frame, forward, m/s"),
        (f"user{k}_vy", -50.0, 50.0, "its velocity minus the ego's, ego frame, left, m/s"),
        (f"user{k}_sin_heading", -1.0, 1.0, "sin(its heading - ego yaw)"),
        (f"user{k}_cos_heading", -1.0, 1.0, "cos(its heading - ego yaw)"),
        (f"user{k}_pedestrian", 0.0, 1.0, "1 for a pedestrian, 0 for a vehicle"),
    ))
"""Fields appended to :data:`STATE_FIELDS` only when ``traffic_density`` or ``pedestrians`` is
non-zero (the default observation space is unchanged): the :data:`NEIGHBOURS` nearest road users
within :data:`NEIGHBOUR_RANGE`, nearest first, 8 entries each; empty slots are zeros."""


NEIGHBOUR_SCALES: tuple[float, ...] = tuple(
    v for _ in range(NEIGHBOURS) for v in (1.0, NEIGHBOUR_RANGE, NEIGHBOUR_RANGE, SPEED_SCALE, SPEED_SCALE,
                                           1.0, 1.0, 1.0))
"""Scaled units of :data:`NEIGHBOUR_FIELDS`: positions over :data:`NEIGHBOUR_RANGE`, velocities over
:data:`SPEED_SCALE`."""


def check_state_units(units: object) -> None:
    """Raise ``ValueError`` unless ``units`` is one of :data:`STATE_UNITS`."""
    if units not in STATE_UNITS:
        raise ValueError(f"state_units must be one of {list(STATE_UNITS)}, got {units!r}")


class StateObservation:
    """The privileged ``state`` vector (float32, ``len(STATE_FIELDS)`` = 28 entries).

    ================  =========================================================  ===========
    field             meaning                                                    range
    ================  =========================================================  ===========
    speed             ego speed, m/s                                             [0, 100]
    lateral_offset    signed offset from the reference path, m (+ left)          [-20, 20]
    sin/cos heading   of ``yaw - path heading``                                  [-1, 1]
    v_par, v_perp     velocity in the path frame, m/s                            [-100, 100]
    curvature_d       path curvature d = 0, 5, 10, 20 m ahead, 1/m (+ left)      [-1, 1]
    preview_x/y_d     path point d = 5, 10, 20, 40 m ahead in the ego frame, m   [-100, 100]
    left/right_edge   distance to the current lane's edges, m (0 off-road)       [0, 10]
    off_road          1 when the ego centre is on no lane                        {0, 1}
    wrong_lane        1 when on no lane within 90 deg of the heading             {0, 1}
    remaining         goal arc length minus progress, m                          [-50, 1000]
    goal_distance     straight-line distance to the goal, m                      [0, 2000]
    last_*            steer, throttle and brake of the last action               [-1, 1], [0, 1]
    slow_fraction     low-speed steps / ``low_speed_steps(dt)`` (10 s), capped   [0, 1]
    ================  =========================================================  ===========

    The ranges are the raw units' (``state_units="raw"``). In the default scaled units every
    entry and its range are divided by its :data:`STATE_SCALES` entry: speeds by 10 m/s, the
    lateral offset by 2 m, curvatures by 0.1 1/m, each preview point by its distance ahead, the
    lane edges by 3.5 m, ``remaining`` and ``goal_distance`` by 100 m; the others are unitless
    already. Values are clipped to their range. Past the end of the path the previews hold the goal.
    With traffic or pedestrians on, :data:`NEIGHBOUR_FIELDS` follow (28 + 6 x 8 = 76 entries;
    scaled by :data:`NEIGHBOUR_SCALES`).
    """

    def __init__(self, config: StateSettings) -> None:
        self.neighbours = config.traffic_density > 0.0 or config.pedestrians > 0.0
        self.fields = STATE_FIELDS + (NEIGHBOUR_FIELDS if self.neighbours else ())
        check_state_units(config.state_units)
        scales = STATE_SCALES + (NEIGHBOUR_SCALES if self.neighbours else ())
        #: per-entry divisor of the raw values (None: raw units)
        self._scale = None if config.state_units == "raw" else np.array(scales, dtype=np.float32)
        low = np.array([f[1] for f in self.fields], dtype=np.float32)
        high = np.array([f[2] for f in self.fields], dtype=np.float32)
        if self._scale is not None:
            low, high = low / self._scale, high / self._scale
        self._low, self._high = low, high
        self._space = gym.spaces.Box(self._low, self._high, dtype=np.float32)
        self._slow_steps = low_speed_steps(config.dt)

    def space(self) -> gym.Space:
        """A ``Box`` with the bounds of :data:`STATE_FIELDS` (and :data:`NEIGHBOUR_FIELDS` with traffic)."""
        return self._space

    def reset(self, view: StepView, rng: np.random.Generator) -> None:
        """Nothing to prepare: everything is read from the view each step."""

    def observe(self, view: StepView) -> np.ndarray:
        """The state vector of the step ``view`` describes."""
        ego = view.ego
        ps = view.path_state
        ref = view.reference
        lane = view.lane_state
        he = ps.heading_error
        rho = ps.progress
        c = math.cos(ego.yaw)
        s = math.sin(ego.yaw)
        values = [ego.speed, ps.lateral, math.sin(he), math.cos(he), ps.v_par, ps.v_perp]
        for d in CURVATURE_DISTANCES:
            values.append(ref.curvature_at(rho + d))
        for d in PREVIEW_DISTANCES:
            px, py = ref.point_at(rho + d)
            dx = px - ego.x
            dy = py - ego.y
            values.append(dx * c + dy * s)
            values.append(-dx * s + dy * c)
        if lane.off_road:
            values += [0.0, 0.0, 1.0]
        else:
            values += [lane.half_width - lane.lat, lane.half_width + lane.lat, 0.0]
        steer, throttle, brake = view.last_control
        slow = view.n_slow / self._slow_steps
        values += [1.0 if lane.wrong_lane else 0.0, ps.remaining, ps.goal_distance,
                   steer, throttle, brake, slow if slow < 1.0 else 1.0]
        if self.neighbours:
            values += neighbour_values(ego, view.vehicles)
        obs = np.array(values, dtype=np.float32)
        if self._scale is not None:
            obs /= self._scale
        np.clip(obs, self._low, self._high, out=obs)
        return obs


def neighbour_values(ego, users) -> list[float]:
    """The :data:`NEIGHBOUR_FIELDS` values of the road users around the ego (nearest first)."""
    near = []
    r2 = NEIGHBOUR_RANGE * NEIGHBOUR_RANGE
    ex, ey = ego.x, ego.y
    for k, u in enumerate(users):
        dx = u.x - ex
        if dx > NEIGHBOUR_RANGE or dx < -NEIGHBOUR_RANGE:  # then d2 > r2 too: skip the squares
            continue
        dy = u.y - ey
        if dy > NEIGHBOUR_RANGE or dy < -NEIGHBOUR_RANGE:
            continue
        d2 = dx ** 2 + dy ** 2
        if d2 <= r2:
            near.append((d2, getattr(u, "id", 0), k, u))  # k: ties keep the users' order, never compare u
    near.sort()
    c, s = math.cos(ego.yaw), math.sin(ego.yaw)
    evx, evy = ego.speed * c, ego.speed * s
    out: list[float] = []
    for _, _, _, u in near[:NEIGHBOURS]:
        dx, dy = u.x - ex, u.y - ey
        vx, vy = u.speed * math.cos(u.yaw) - evx, u.speed * math.sin(u.yaw) - evy
        dh = u.yaw - ego.yaw
        out += [1.0, dx * c + dy * s, -dx * s + dy * c, vx * c + vy * s, -vx * s + vy * c,
                math.sin(dh), math.cos(dh), 1.0 if getattr(u, "kind", "vehicle") == "pedestrian" else 0.0]
    out += [0.0] * (8 * NEIGHBOURS - len(out))
    return out
