"""A route's reference path: the projection of the ego onto it (:class:`PathState`) and its shape ahead.

The reward, the terminations and success are measured along it; only the privileged ``state``
observation shows it to an agent.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from town_gym.angles import wrap_angle
from town_gym.vehicle.dynamics import EgoState


@dataclass(frozen=True, slots=True)
class PathState:
    """The ego's pose relative to the route's reference path.

    Attributes:
        progress: arc length of the projection onto the reference polyline, m (extrapolated
            along the first and last segments before the start and past the end).
        lateral: signed distance to the polyline, m, positive left of the path direction.
        distance: unsigned distance to the polyline, m (``d_lat`` of the reward).
        heading_error: ``wrap(yaw - path heading)``, rad.
        e_head: normalised heading error ``|heading_error| / pi`` in ``[0, 1]``.
        path_heading: tangent heading at the projection, rad.
        v_par: velocity along the tangent, m/s.
        v_perp: velocity across the tangent, m/s, positive left.
        index: segment of the projection (vertex ``index`` to ``index + 1``).
        goal_distance: straight-line distance from the ego centre to the goal, m.
        remaining: goal arc length minus progress, m.
    """

    progress: float
    lateral: float
    distance: float
    heading_error: float
    e_head: float
    path_heading: float
    v_par: float
    v_perp: float
    index: int
    goal_distance: float
    remaining: float


class ReferencePath:
    """A route's reference polyline, precomputed as Python floats for per-step queries.

    The projection searches a window of segments around the previous one (a few behind, and ahead
    as far as the car can move in one step plus a margin), never the whole path.

    Args:
        route: the :class:`town_gym.road.town.Route`.
    """

    BACK = 4  # segments searched behind the previous projection
    AHEAD = 6  # segments searched ahead beyond the step's travel

    def __init__(self, route) -> None:
        path = np.asarray(route.path, dtype=np.float64)
        if path.ndim != 2 or path.shape[0] < 2 or path.shape[1] != 2:
            raise ValueError(f"route {route.town}/{route.name}: path must be (N >= 2, 2)")
        self.route = route
        self.xs = path[:, 0].tolist()
        self.ys = path[:, 1].tolist()
        self.s = np.asarray(route.s, dtype=np.float64).tolist()
        self.h = np.asarray(route.heading, dtype=np.float64).tolist()
        n = len(self.xs)
        self.n_seg = n - 1
        tx, ty, ln, ds = [], [], [], []
        for j in range(self.n_seg):
            dx = self.xs[j + 1] - self.xs[j]
            dy = self.ys[j + 1] - self.ys[j]
            length = math.hypot(dx, dy)
            if length <= 1e-9:
                raise ValueError(f"route {route.town}/{route.name}: repeated path point at index {j}")
            tx.append(dx / length)
            ty.append(dy / length)
            ln.append(length)
            ds.append((self.s[j + 1] - self.s[j]) / length)
        self.tx, self.ty, self.seg_len, self.seg_scale = tx, ty, ln, ds
        self.dh = [wrap_angle(self.h[j + 1] - self.h[j]) for j in range(self.n_seg)]
        # curvature at vertices: heading change over the arc between the neighbouring vertices
        kappa = []
        for j in range(n):
            a, b = max(j - 1, 0), min(j + 1, n - 1)
            span = self.s[b] - self.s[a]
            kappa.append(wrap_angle(self.h[b] - self.h[a]) / span if span > 0 else 0.0)
        self.kappa = kappa
        self.length = self.s[-1]
        self.goal = (float(route.goal[0]), float(route.goal[1]))
        j, u, rho, _, _ = self._project_range(self.goal[0], self.goal[1], 0, self.n_seg)
        self.goal_progress = rho

    def _project_range(self, x: float, y: float, j0: int, j1: int) -> tuple[int, float, float, float, float]:
        """Best projection over segments ``j0 .. j1 - 1``: (segment, u, progress, lateral, d^2)."""
        xs, ys, tx, ty, ln = self.xs, self.ys, self.tx, self.ty, self.seg_len
        last = self.n_seg - 1
        best_j, best_u, best_d2 = j0, 0.0, math.inf
        for j in range(j0, j1):
            dx = x - xs[j]
            dy = y - ys[j]
            u = dx * tx[j] + dy * ty[j]
            if u < 0.0 and j > 0:
                u = 0.0
            elif u > ln[j] and j < last:
                u = ln[j]
            ex = dx - u * tx[j]
            ey = dy - u * ty[j]
            d2 = ex * ex + ey * ey
            if d2 < best_d2:
                best_j, best_u, best_d2 = j, u, d2
        j = best_j
        dx = x - xs[j]
        dy = y - ys[j]
        cross = tx[j] * dy - ty[j] * dx
        d = math.sqrt(best_d2)
        lateral = d if cross >= 0.0 else -d
        rho = self.s[j] + best_u * self.seg_scale[j]
        return j, best_u, rho, lateral, best_d2

    def project(self, ego: EgoState, hint: int | None, dt: float) -> PathState:
        """Project the ego onto the path.

        Args:
            ego: the ego state.
            hint: segment of the previous projection, or ``None`` for a full search (reset).
            dt: control step, s (bounds how far the car moved since the hint).

        Returns:
            The path state.
        """
        x, y = ego.x, ego.y
        if hint is None:
            j0, j1 = 0, self.n_seg
        else:
            # the segments the step's travel can reach from the end of the hint's, by arc length (a
            # count of shortest segments scanned whole paths with a near-zero one, as at lane joins)
            j0 = hint - self.BACK if hint > self.BACK else 0
            ahead = self.s[hint + 1] + ego.speed * dt
            j1 = bisect.bisect_left(self.s, ahead, hint + 1) + self.AHEAD
            if j1 > self.n_seg:
                j1 = self.n_seg
        j, u, rho, lateral, d2 = self._project_range(x, y, j0, j1)
        frac = u / self.seg_len[j]
        if frac < 0.0:
            frac = 0.0
        elif frac > 1.0:
            frac = 1.0
        ph = self.h[j] + frac * self.dh[j]
        he = wrap_angle(ego.yaw - ph)
        rel = ego.yaw + ego.slip - ph
        v = ego.speed
        gx, gy = self.goal
        return PathState(
            rho, lateral, abs(lateral), he, abs(he) / math.pi, ph, v * math.cos(rel), v * math.sin(rel), j,
            math.hypot(x - gx, y - gy), self.goal_progress - rho,
        )

    def point_at(self, s: float) -> tuple[float, float]:
        """Point of the path at arc length ``s``, m (clamped to the path's ends)."""
        if s <= 0.0:
            return self.xs[0], self.ys[0]
        if s >= self.length:
            return self.xs[-1], self.ys[-1]
        j = bisect.bisect_right(self.s, s) - 1
        f = (s - self.s[j]) / (self.s[j + 1] - self.s[j])
        return self.xs[j] + f * (self.xs[j + 1] - self.xs[j]), self.ys[j] + f * (self.ys[j + 1] - self.ys[j])

    def heading_at(self, s: float) -> float:
        """Tangent heading at arc length ``s``, rad (clamped to the path's ends)."""
        if s <= 0.0:
            return self.h[0]
        if s >= self.length:
            return self.h[-1]
        j = bisect.bisect_right(self.s, s) - 1
        f = (s - self.s[j]) / (self.s[j + 1] - self.s[j])
        return wrap_angle(self.h[j] + f * self.dh[j])

    def curvature_at(self, s: float) -> float:
        """Path curvature at arc length ``s``, 1/m, positive for a left turn (0 past the ends)."""
        if s < 0.0 or s > self.length:
            return 0.0
        j = bisect.bisect_right(self.s, s) - 1
        if j >= self.n_seg:
            return self.kappa[-1]
        f = (s - self.s[j]) / (self.s[j + 1] - self.s[j])
        return self.kappa[j] + f * (self.kappa[j + 1] - self.kappa[j])
