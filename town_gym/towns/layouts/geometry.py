"""Geometry of the town builders: lane dimensions, arcs, reference-line pieces, polygons, rasters.

Lane classes: every lane is a highway-env ``StraightLane`` or ``CircularLane`` (roads are built
from straight and circular pieces, lane offsets of an arc are concentric arcs, connectors are
arc + straight combinations, S-shaped lane shifts are two arcs), so lane geometry is exact and the
lane index can project onto it analytically. We deviate from the design sketch's use of
``SineLane`` / ``PolyLane`` here on purpose: a sine lane's lateral offset is not a constant-width
lane, and ``PolyLane*`` lanes approximate headings per 1 m sample and project slowly.
``PolyLaneFixedWidth`` remains the fallback of :func:`connector_pieces` for a shape no arc fits
(none of the four towns needs it). Arcs longer than 90 deg are split, because highway-env's
``CircularLane.local_coordinates`` wraps the phase to +-180 deg around its start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from highway_env.road.lane import AbstractLane, CircularLane, LineType, StraightLane

from town_gym.angles import wrap_angle

LANE_WIDTH = 3.5  # metres
SIDEWALK = 3.0  # metres
CURB = 0.3  # metres
CORNER_RADIUS = 8.0  # metres, curb radius at junction corners (inner edge of right turns)

NO_LINES = (LineType.NONE, LineType.NONE)  # highway-env line types of every built lane


def arc_lane(
    center, radius: float, phi_start: float, phi_end: float, width: float = LANE_WIDTH
) -> CircularLane:
    """A highway-env ``CircularLane`` from polar angles in our y-up frame.

    highway-env's ``clockwise`` flag is named for its y-down drawing: ``clockwise=True`` makes the
    phase grow along the lane, i.e. counter-clockwise travel in our y-up frame. Its lateral
    coordinate is then positive towards the centre (the left of CCW travel) and, for
    ``clockwise=False``, away from it (the left of CW travel): positive to the left in both cases,
    as our frame convention requires.
    """
    if radius <= 0:
        raise ValueError(f"arc radius must be positive, got {radius}")
    return CircularLane(
        center, radius, phi_start, phi_end, clockwise=phi_end > phi_start, width=width, line_types=NO_LINES
    )


@dataclass(frozen=True)
class Piece:
    """A straight (curvature 0) or circular piece of a reference line.

    Attributes:
        x, y: start point, metres.
        heading: start heading, radians.
        length: arc length, metres.
        curvature: signed curvature, 1/m (positive turns left).
    """

    x: float
    y: float
    heading: float
    length: float
    curvature: float = 0.0

    @property
    def end_heading(self) -> float:
        """Heading at the end of the piece, radians."""
        return self.heading + self.curvature * self.length

    def point(self, t: float, off: float = 0.0) -> np.ndarray:
        """Point at arc length ``t`` along the piece, shifted ``off`` metres to its left."""
        h = self.heading
        if self.curvature == 0.0:
            return np.array(
                [
                    self.x + t * math.cos(h) - off * math.sin(h),
                    self.y + t * math.sin(h) + off * math.cos(h),
                ]
            )
        hh = h + self.curvature * t
        r = 1.0 / self.curvature
        cx, cy = self.x - r * math.sin(h), self.y + r * math.cos(h)
        return np.array([cx + (r - off) * math.sin(hh), cy - (r - off) * math.cos(hh)])

    def heading_at(self, t: float) -> float:
        """Heading at arc length ``t``, radians."""
        return self.heading + self.curvature * t

    def sample(
        self, off: float = 0.0, t0: float = 0.0, t1: float | None = None, ds: float = 1.0
    ) -> np.ndarray:
        """(N, 2) samples between ``t0`` and ``t1`` at offset ``off`` (two points for a line)."""
        t1 = self.length if t1 is None else t1
        n = 2 if self.curvature == 0.0 else max(2, int(math.ceil(abs(t1 - t0) / ds)) + 1)
        return np.array([self.point(t, off) for t in np.linspace(t0, t1, n)])

    def lane(self, off: float, reverse: bool, width: float = LANE_WIDTH) -> AbstractLane:
        """The highway-env lane along this piece at offset ``off`` (left of the piece direction)."""
        if self.curvature == 0.0:
            a, b = self.point(0.0, off), self.point(self.length, off)
            if reverse:
                a, b = b, a
            return StraightLane(a, b, width=width, line_types=NO_LINES)
        r = 1.0 / self.curvature
        h = self.heading
        center = np.array([self.x - r * math.sin(h), self.y + r * math.cos(h)])
        if self.curvature > 0:  # left curve: the centre is on the left, phase grows
            radius = r - off
            p0 = h - math.pi / 2
            p1 = p0 + self.length * self.curvature
        else:  # right curve: the centre is on the right, phase falls
            radius = -r + off
            p0 = h + math.pi / 2
            p1 = p0 + self.length * self.curvature
        if reverse:
            p0, p1 = p1, p0
        return arc_lane(center, radius, p0, p1, width)


class Pen:
    """Draws a G1 reference line from a start pose: ``Pen(x, y, heading_deg).line(50).arc(20, 90)``."""

    def __init__(self, x: float, y: float, heading_deg: float) -> None:
        self.x, self.y, self.h = float(x), float(y), math.radians(heading_deg)
        self.pieces: list[Piece] = []

    def line(self, length: float) -> Pen:
        """Append a straight piece of ``length`` metres."""
        if length > 1e-9:
            p = Piece(self.x, self.y, self.h, float(length), 0.0)
            self._append(p)
        return self

    def arc(self, radius: float, angle_deg: float) -> Pen:
        """Append an arc of ``radius`` metres turning ``angle_deg`` degrees (positive: left)."""
        # arcs longer than 90 deg are split: highway-env's CircularLane.local_coordinates wraps the
        # phase to +-180 deg around the start, which breaks for longer arcs
        n = max(1, int(math.ceil(abs(angle_deg) / 90.0 - 1e-9)))
        ang = math.radians(angle_deg) / n
        for _ in range(n):
            self._append(Piece(self.x, self.y, self.h, abs(ang) * radius, math.copysign(1.0 / radius, ang)))
        return self

    def to_x(self, x: float) -> Pen:
        """Straight on to the given x (heading must be east or west)."""
        return self.line(abs(x - self.x))

    def to_y(self, y: float) -> Pen:
        """Straight on to the given y (heading must be north or south)."""
        return self.line(abs(y - self.y))

    def _append(self, p: Piece) -> None:
        self.pieces.append(p)
        end = p.point(p.length)
        self.x, self.y, self.h = float(end[0]), float(end[1]), p.end_heading


def box(cx: float, cy: float, w: float, h: float, heading: float = 0.0) -> np.ndarray:
    """Counter-clockwise rectangle centred at (cx, cy), size w x h metres, rotated by ``heading``."""
    c, s = math.cos(heading), math.sin(heading)
    pts = np.array([[-w / 2, -h / 2], [w / 2, -h / 2], [w / 2, h / 2], [-w / 2, h / 2]])
    return pts @ np.array([[c, s], [-s, c]]) + np.array([cx, cy])


def connector_pieces(p0: np.ndarray, h0: float, p1: np.ndarray, h1: float) -> list[Piece] | np.ndarray:
    """G1 connector from pose (p0, h0) to pose (p1, h1).

    Through (collinear) moves get a straight; turns get one arc, plus a straight on the longer side
    when the two rays meet at unequal distances; parallel offset moves get a symmetric S of two
    arcs. Anything else (never used by our towns) falls back to a dense cubic Hermite polyline for
    a ``PolyLaneFixedWidth``.
    """
    d = p1 - p0
    dist = float(np.hypot(*d))
    c0, s0 = math.cos(h0), math.sin(h0)
    th = wrap_angle(h1 - h0)
    along = d[0] * c0 + d[1] * s0
    across = -d[0] * s0 + d[1] * c0
    if abs(th) < 1e-6:
        if abs(across) < 1e-6 and along > 0:
            return [Piece(p0[0], p0[1], h0, along, 0.0)]
        if along > 0 and abs(across) < along:
            # S curve of two equal arcs: across = 2R(1 - cos a), along = 2R sin a
            a = 2.0 * math.atan2(abs(across), along)
            r = along / (2.0 * math.sin(a))
            sgn = 1.0 if across > 0 else -1.0
            first = Piece(p0[0], p0[1], h0, r * a, sgn / r)
            m = first.point(first.length)
            return [first, Piece(m[0], m[1], first.end_heading, r * a, -sgn / r)]
    elif abs(abs(th) - math.pi) < 1e-6 and abs(along) < 1e-6 and abs(across) > 1e-3:
        # U-turn (median crossover): a half circle
        r = abs(across) / 2.0  # two quarter circles (see Pen.arc on long CircularLanes)
        first = Piece(p0[0], p0[1], h0, math.pi * r / 2, math.copysign(1.0 / r, across))
        m = first.point(first.length)
        return [first, Piece(m[0], m[1], first.end_heading, math.pi * r / 2, math.copysign(1.0 / r, across))]
    elif abs(math.sin(th)) > 1e-3:
        c1, s1 = math.cos(h1), math.sin(h1)
        det = c0 * s1 - s0 * c1
        a = (d[0] * s1 - d[1] * c1) / det
        b = (c0 * d[1] - s0 * d[0]) / det
        if a > 0 and b > 0:
            tl = min(a, b)
            r = tl / math.tan(abs(th) / 2.0)
            pieces = []
            x, y = float(p0[0]), float(p0[1])
            if a - tl > 1e-6:
                pieces.append(Piece(x, y, h0, a - tl, 0.0))
                x, y = x + (a - tl) * c0, y + (a - tl) * s0
            arc = Piece(x, y, h0, r * abs(th), math.copysign(1.0 / r, th))
            pieces.append(arc)
            if b - tl > 1e-6:
                e = arc.point(arc.length)
                pieces.append(Piece(e[0], e[1], h1, b - tl, 0.0))
            return pieces
    # fallback: cubic Hermite
    k = dist / 2.0
    t = np.linspace(0.0, 1.0, max(4, int(dist / 0.5) + 1))[:, None]
    m0 = k * np.array([c0, s0])
    m1 = k * np.array([math.cos(h1), math.sin(h1)])
    h00 = 2 * t**3 - 3 * t**2 + 1
    h10 = t**3 - 2 * t**2 + t
    h01 = -2 * t**3 + 3 * t**2
    h11 = t**3 - t**2
    return h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1


def corner_curve(pa: np.ndarray, ua: float, pb: np.ndarray, ub: float, n: int = 12) -> np.ndarray:
    """Rounded curb between two neighbouring junction legs.

    From the left edge of one leg (at ``pa``, outward direction ``ua``) to the right edge of the next
    leg counter-clockwise (at ``pb``, outward ``ub``): a rational quadratic Bezier (a circular arc
    when the two tangent lengths are equal), or a straight line when the edges do not converge.
    """
    da = np.array([-math.cos(ua), -math.sin(ua)])  # along edge a towards the junction
    db = np.array([math.cos(ub), math.sin(ub)])  # along edge b away from it
    # pa + al * da = pb - be * db
    det = da[0] * db[1] - da[1] * db[0]
    d = pb - pa
    if abs(det) > 1e-6:
        al = (d[0] * db[1] - d[1] * db[0]) / det
        be = (da[0] * d[1] - da[1] * d[0]) / det
        if al > 0.05 and be > 0.05:
            c = pa + al * da
            phi = wrap_angle(math.atan2(db[1], db[0]) - math.atan2(da[1], da[0]))
            w = math.cos(phi / 2)
            t = np.linspace(0, 1, n)[:, None]
            num = (1 - t) ** 2 * pa + 2 * w * t * (1 - t) * c + t**2 * pb
            den = (1 - t) ** 2 + 2 * w * t * (1 - t) + t**2
            return num / den
    return np.array([pa, pb])


def convex_hull(pts: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (monotone chain)."""
    p = sorted(map(tuple, np.asarray(pts, dtype=float)))

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for q in p:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], q) <= 0:
            lower.pop()
        lower.append(q)
    for q in reversed(p):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], q) <= 0:
            upper.pop()
        upper.append(q)
    return np.array(lower[:-1] + upper[:-1])


def rasterize(poly: np.ndarray, occ: np.ndarray, x0: float, y0: float, res: float) -> None:
    """Mark the cells of ``occ`` (rows = y) whose centres lie inside ``poly`` (even-odd rule)."""
    ny, nx = occ.shape
    i0 = max(0, int((poly[:, 0].min() - x0) / res))
    i1 = min(nx, int(math.ceil((poly[:, 0].max() - x0) / res)) + 1)
    j0 = max(0, int((poly[:, 1].min() - y0) / res))
    j1 = min(ny, int(math.ceil((poly[:, 1].max() - y0) / res)) + 1)
    if i1 <= i0 or j1 <= j0:
        return
    xs = x0 + (np.arange(i0, i1) + 0.5) * res
    ys = y0 + (np.arange(j0, j1) + 0.5) * res
    inside = np.zeros((len(ys), len(xs)), dtype=bool)
    a = poly
    b = np.roll(poly, -1, axis=0)
    for (ax, ay), (bx, by) in zip(a, b, strict=True):
        if ay == by:
            continue
        lo, hi = min(ay, by), max(ay, by)
        rows = (ys >= lo) & (ys < hi)
        if not rows.any():
            continue
        yr = ys[rows]
        xc = ax + (yr - ay) * (bx - ax) / (by - ay)
        inside[rows] ^= xs[None, :] < xc[:, None]
    occ[j0:j1, i0:i1] |= inside


def dilate(occ: np.ndarray, k: int) -> np.ndarray:
    """Square dilation of a boolean grid by ``k`` cells."""
    out = occ.copy()
    for _ in range(k):
        o = out.copy()
        o[1:] |= out[:-1]
        o[:-1] |= out[1:]
        o[:, 1:] |= out[:, :-1]
        o[:, :-1] |= out[:, 1:]
        out = o
    return out
