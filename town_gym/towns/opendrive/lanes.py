"""A highway-env lane with a sampled centre line and a varying width: :class:`SampledLane`.

OpenDRIVE lanes are lateral offsets of a line/arc reference line by cubic polynomials (lane
offset plus the widths of the lanes inside them), so in general their centre line is neither a
line nor an arc and their width varies. :class:`SampledLane` holds the centre line as a polyline
(samples every <= 0.5 m of reference s, so the chord error is below 4 mm down to 8 m radius),
its exact heading and width at each sample, and uses the polyline's arc length as the lane's
``s`` (0 at its start in the direction of travel).

Conventions (``docs/architecture.md``, "Frames and units"): world frame x east, y north; the
lateral coordinate is positive to the LEFT of the direction of travel, as highway-env's
``StraightLane`` in this y-up frame. ``position(s, lat)`` offsets the interpolated centre point
along the normal of the interpolated heading; ``local_coordinates`` projects onto the nearest
polyline segment (as ``town_gym.road.town.LaneIndex`` does), and both extend the lane straight beyond
its ends along its first / last segment.

The lane index of :mod:`town_gym.road.town` reads :meth:`SampledLane.samples` (the polyline and the
width at each vertex) instead of resampling the lane, so it sees exactly this geometry.
"""

from __future__ import annotations

from town_gym import quiet_highway_env  # noqa: F401  (before highway-env: the caller's os.environ kept)

# isort: split

import numpy as np
from highway_env.road.lane import AbstractLane, LineType


class SampledLane(AbstractLane):
    """A lane given by centre-line samples with headings and widths.

    Args:
        points: ``(N, 2)`` centre-line points in the direction of travel, metres (N >= 2).
        headings: ``(N,)`` heading of the centre line at each point, radians.
        widths: ``(N,)`` lane width at each point, metres.
        line_types: highway-env line types of the left and right edge (drawing only).
        speed_limit: m/s.
        forbidden: highway-env's flag (lane changes into it are forbidden).
        priority: highway-env's priority.
    """

    def __init__(
        self,
        points: np.ndarray,
        headings: np.ndarray,
        widths: np.ndarray,
        line_types: tuple[LineType, LineType] | None = None,
        speed_limit: float = 20.0,
        forbidden: bool = False,
        priority: int = 0,
    ) -> None:
        p = np.asarray(points, dtype=np.float64)
        h = np.asarray(headings, dtype=np.float64)
        w = np.asarray(widths, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2 or h.shape != (len(p),) or w.shape != (len(p),):
            raise ValueError(
                f"SampledLane needs (N, 2) points with N >= 2 and (N,) headings and widths; got "
                f"{p.shape}, {h.shape}, {w.shape}"
            )
        seg = np.hypot(*np.diff(p, axis=0).T)
        keep = np.concatenate([[True], seg > 1e-9])
        p, h, w = p[keep], h[keep], w[keep]
        if len(p) < 2:
            raise ValueError("SampledLane needs two distinct points")
        d = np.diff(p, axis=0)
        seg = np.hypot(d[:, 0], d[:, 1])
        self._p = p
        self._u = d / seg[:, None]
        self._seg = seg
        self._s = np.concatenate([[0.0], np.cumsum(seg)])
        self._h = np.unwrap(h)
        self._w = w
        self.length = float(self._s[-1])
        self.line_types = list(line_types) if line_types is not None else [LineType.NONE, LineType.NONE]
        self.speed_limit = speed_limit
        self.forbidden = forbidden
        self.priority = priority

    # ---- highway-env's lane interface -------------------------------------------------------
    def position(self, longitudinal: float, lateral: float) -> np.ndarray:
        """World point at lane coordinates (s, lat), metres; beyond the ends the lane goes straight."""
        s = float(longitudinal)
        if s <= 0.0:
            base = self._p[0] + s * self._u[0]
        elif s >= self.length:
            base = self._p[-1] + (s - self.length) * self._u[-1]
        else:
            j = int(np.searchsorted(self._s, s, side="right")) - 1
            base = self._p[j] + (s - self._s[j]) * self._u[j]
        h = self.heading_at(s)
        return base + float(lateral) * np.array([-np.sin(h), np.cos(h)])

    def local_coordinates(self, position: np.ndarray) -> tuple[float, float]:
        """(s, lat) of a world point, metres: projection onto the nearest centre-line segment."""
        q = np.asarray(position, dtype=np.float64)
        d = q - self._p[:-1]
        t = d[:, 0] * self._u[:, 0] + d[:, 1] * self._u[:, 1]
        tc = np.clip(t, 0.0, self._seg)
        if t[0] < 0.0:
            tc[0] = t[0]
        if t[-1] > self._seg[-1]:
            tc[-1] = t[-1]
        ex = d[:, 0] - tc * self._u[:, 0]
        ey = d[:, 1] - tc * self._u[:, 1]
        d2 = ex * ex + ey * ey
        j = int(np.argmin(d2))
        lat = float(self._u[j, 0] * d[j, 1] - self._u[j, 1] * d[j, 0])
        if tc[j] != t[j]:  # foot at a vertex: distance to it, signed by the side
            lat = float(np.copysign(np.sqrt(d2[j]), lat))
        return float(self._s[j] + tc[j]), lat

    def heading_at(self, longitudinal: float) -> float:
        """Heading at s, radians (interpolated between samples; constant beyond the ends)."""
        return float(np.interp(longitudinal, self._s, self._h))

    def width_at(self, longitudinal: float) -> float:
        """Width at s, metres (interpolated between samples; constant beyond the ends)."""
        return float(np.interp(longitudinal, self._s, self._w))

    def to_config(self) -> dict:
        """highway-env's lane serialisation."""
        return {
            "class_path": f"{type(self).__module__}.{type(self).__name__}",
            "config": {
                "points": self._p.tolist(),
                "headings": self._h.tolist(),
                "widths": self._w.tolist(),
                "line_types": list(self.line_types),
                "speed_limit": self.speed_limit,
                "forbidden": self.forbidden,
                "priority": self.priority,
            },
        }

    @classmethod
    def from_config(cls, config: dict) -> SampledLane:
        """Inverse of :meth:`to_config` (its ``"config"`` part)."""
        return cls(**config)

    # ---- for the lane index ----------------------------------------------------------------
    def samples(self) -> tuple[np.ndarray, np.ndarray]:
        """The centre-line polyline ``(N, 2)`` and the width at each vertex ``(N,)``, metres (copies)."""
        return self._p.copy(), self._w.copy()

    @property
    def s_samples(self) -> np.ndarray:
        """Arc length of each centre-line vertex, metres (a copy)."""
        return self._s.copy()
