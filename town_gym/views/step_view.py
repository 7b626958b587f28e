"""What an observation may read of one control step: a frozen view the environment builds per step.

Observation types (:mod:`town_gym.views.observations`) get a :class:`StepView`, never the environment,
so they cannot reach into its internals and tests can build one without an env.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from town_gym.road.lane_monitor import LaneMonitor, LaneState
from town_gym.routes.reference_path import PathState, ReferencePath
from town_gym.vehicle.dynamics import EgoParams, EgoState, initial_state

if TYPE_CHECKING:  # pragma: no cover
    from town_gym.road.town import Route, Town


@dataclass(frozen=True, slots=True)
class StepView:
    """The state of one control step (after ``reset`` or ``step``), as observations see it.

    Attributes:
        town: the episode's :class:`town_gym.road.town.Town`.
        route: the episode's :class:`town_gym.road.town.Route`.
        ego: the ego's :class:`town_gym.vehicle.dynamics.EgoState` (x, y in m, yaw in rad, speed in m/s,
            length and width in m, ...).
        vehicles: other vehicles as ``EgoState``-like objects (an empty tuple: traffic is off).
        path_state: the ego's :class:`town_gym.routes.reference_path.PathState` on the reference path.
        reference: the route's :class:`town_gym.routes.reference_path.ReferencePath` (privileged: only
            the ``state`` observation reads it).
        lane_state: the ego's :class:`town_gym.road.lane_monitor.LaneState`. The lane monitor updates
            it in place, so it describes the step the view was built for only until the next step.
        last_control: ``(steer, throttle, brake)`` of the last action (zeros after reset).
        n_slow: consecutive steps below the low-speed threshold, this one included (steps).
    """

    town: Town
    route: Route
    ego: EgoState
    vehicles: tuple
    path_state: PathState
    reference: ReferencePath
    lane_state: LaneState
    last_control: tuple[float, float, float]
    n_slow: int


def view_at_rest(town: Town, route: Route, x: float, y: float, yaw: float,
                 params: EgoParams | None = None) -> StepView:
    """The view of a car at rest at a pose on a route, as the env builds it at reset (no env needed).

    Args:
        town: the town.
        route: a route of ``town`` (its reference path gives the path state).
        x: ego centre x, m.
        y: ego centre y, m.
        yaw: ego heading, rad.
        params: the car (default ``EgoParams()``).
    """
    ego = initial_state(params if params is not None else EgoParams(), x, y, yaw)
    reference = ReferencePath(route)
    return StepView(town, route, ego, (), reference.project(ego, None, 0.0), reference,
                    LaneMonitor(town).reset(ego), (0.0, 0.0, 0.0), 0)
