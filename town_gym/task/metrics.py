"""Per-episode metrics, as the paper reports them (section "Evaluation Protocol and Metrics").

At the end of an episode the environment puts :meth:`EpisodeMetrics.summary` into
``info["episode_metrics"]`` (``info["episode"]`` is left to Gymnasium's ``RecordEpisodeStatistics``
and SB3's ``Monitor``):

==================  ==========================================================================
key                 meaning
==================  ==========================================================================
success             the episode ended by reaching the goal (within 2.0 m)
distance_m          distance travelled by the ego centre, m (sum of per-step displacements)
collisions          collision events
lane_invasions      lane-invasion events
mean_off_center_m   mean over steps of the distance to the reference path, m
mean_heading_error  mean over steps of ``|wrap(yaw - path heading)|``, rad
mean_speed_kmh      mean over steps of the ego speed, km/h
termination         the termination mode (or ``"timeout"``)
town, route         the episode's town and route
steps               control steps taken
return              sum of rewards
==================  ==========================================================================

Distance-normalised rates (collisions/km, invasions/100 m) are computed by the evaluation code
from the summed counts and distances of many episodes, as the paper does, never per episode.
"""

from __future__ import annotations

KMH = 3.6


class EpisodeMetrics:
    """Accumulates one episode's metrics step by step."""

    __slots__ = ("steps", "distance", "collisions", "invasions", "sum_off_center", "sum_heading", "sum_speed",
                 "ret")

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Clear the accumulators (at env reset)."""
        self.steps = 0
        self.distance = 0.0
        self.collisions = 0
        self.invasions = 0
        self.sum_off_center = 0.0
        self.sum_heading = 0.0
        self.sum_speed = 0.0
        self.ret = 0.0

    def add(self, step_distance: float, off_center: float, heading_error: float, speed: float,
            invasions: int, collisions: int, reward: float) -> None:
        """Add one step.

        Args:
            step_distance: distance moved this step, m.
            off_center: distance to the reference path, m.
            heading_error: absolute heading error, rad.
            speed: ego speed, m/s.
            invasions: new lane-invasion events.
            collisions: new collision events.
            reward: the step's reward.
        """
        self.steps += 1
        self.distance += step_distance
        self.sum_off_center += off_center
        self.sum_heading += heading_error
        self.sum_speed += speed
        self.invasions += invasions
        self.collisions += collisions
        self.ret += reward

    def summary(self, termination: str, town: str, route: str) -> dict:
        """The episode's metrics (see the module docstring for the keys)."""
        n = max(self.steps, 1)
        return {
            "success": termination == "goal",
            "distance_m": self.distance,
            "collisions": self.collisions,
            "lane_invasions": self.invasions,
            "mean_off_center_m": self.sum_off_center / n,
            "mean_heading_error": self.sum_heading / n,
            "mean_speed_kmh": self.sum_speed / n * KMH,
            "termination": termination,
            "town": town,
            "route": route,
            "steps": self.steps,
            "return": self.ret,
        }
