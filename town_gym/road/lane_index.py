"""The lane index: which lanes contain a point, and which lane is closest, without a full scan.

The :class:`LaneIndex` answers "which lanes contain this point" and "which lane is closest" without
calling highway-env's generic ``local_coordinates`` (slow for ``PolyLane`` and a full scan in
``RoadNetwork.get_closest_lane_index``). It samples every lane's centre line once (exact two-point
segments for straight pieces, <= 0.5 m chords for curves, whose chord error is below 4 mm for the
8 m minimum radius), buckets the segments into a uniform grid and projects points with a compiled
kernel that only looks at the segments of one cell. Frames as in :mod:`town_gym.road.town`: x east,
y north, metres; a lane's lateral coordinate is positive to the LEFT of its direction of travel.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numba
import numpy as np
from highway_env.road.lane import AbstractLane, CircularLane, SineLane, StraightLane

from town_gym.angles import wrap_angle

LaneId = tuple[str, str, int]
"""A highway-env lane index: (from node, to node, lane number)."""


# Columns of the packed per-segment float table: chord start, unit direction, chord length, half
# width, lane s at the start, s per chord metre; for arcs also centre, radius, start phase, +1/-1
# for counter-clockwise / clockwise travel (y-up) and the segment's arc length.
_AX, _AY, _UX, _UY, _LEN, _HW, _S0, _SCALE, _CX, _CY, _R, _PHI, _DIR, _SLEN = range(14)
_NF = 14
# Columns of the packed per-segment int table: lane number, first / last segment of its lane, kind
# (_ARC: 0 a straight piece, 1 an exact arc, _CHORD a chord of a sampled curve).
_LANE, _FIRST, _LAST, _ARC = range(4)
_CHORD = 2

_wrap_jit = numba.njit(cache=True, inline="always")(wrap_angle)  # the kernels' copy of the one helper

_CURVE_SPACING = 0.5  # metres between centre-line samples of curved lanes
END_TOLERANCE = 1e-3
"""Metres beyond either end of a lane that still count as on it (``locate``, ``lanes_at``).

A lane's first and last point locate in it although their projection falls a rounding error
outside ``[0, length]`` (CARLA's waypoints at ``s = 0`` of a lane lie up to 2e-5 m before our
lane's start, where the predecessor also ends); the reported ``s`` is clamped to the lane.
"""
_STRAIGHT_PIECE = 5.0  # metres; straight lanes are cut into pieces so that grid boxes stay tight


@numba.njit(cache=True, inline="always")
def _arc_local(x, y, j, fl):  # pragma: no cover
    """Local coordinates on exact arc ``j``: ``(sl, lat, cx, cy)``.

    Arc length from its start (not clamped), lateral offset from its circle (left positive) and
    the point relative to its centre.
    """
    cx = x - fl[j, _CX]
    cy = y - fl[j, _CY]
    r = math.sqrt(cx * cx + cy * cy)
    dphi = _wrap_jit(math.atan2(cy, cx) - fl[j, _PHI])
    return fl[j, _DIR] * dphi * fl[j, _R], fl[j, _DIR] * (fl[j, _R] - r), cx, cy


@numba.njit(cache=True, inline="always")
def _straight_local(x, y, j, fl):  # pragma: no cover
    """Local coordinates on straight piece or chord ``j``: ``(t, lat, dx, dy)``.

    Metres along it from its start (not clamped), lateral offset from its line (left positive) and
    the point relative to its start.
    """
    dx = x - fl[j, _AX]
    dy = y - fl[j, _AY]
    return dx * fl[j, _UX] + dy * fl[j, _UY], fl[j, _UX] * dy - fl[j, _UY] * dx, dx, dy


@numba.njit(cache=True, inline="always")
def _clamp(along, length, j, it):  # pragma: no cover
    """``along`` clamped to ``[0, length]``, except past the ends of the lane (extended there)."""
    if along < 0.0 and it[j, _FIRST] == 0:
        return 0.0
    if along > length and it[j, _LAST] == 0:
        return length
    return along


@numba.njit(cache=True, inline="always")
def _arc_project(x, y, j, fl, it):  # pragma: no cover
    """Projection on exact arc ``j``, ends clamped as :func:`_clamp`: ``(s, lat, d2, tc, clamped)``.

    Lane s at the foot, lateral offset from the circle, squared distance to the foot, clamped arc
    length and whether the clamp moved it (then the distance is ``sqrt(d2)``, not ``|lat|``).
    """
    sl, lat, cx, cy = _arc_local(x, y, j, fl)
    tc = _clamp(sl, fl[j, _SLEN], j, it)
    if tc == sl:
        return fl[j, _S0] + tc, lat, lat * lat, tc, False
    rad = fl[j, _R]
    ph = fl[j, _PHI] + fl[j, _DIR] * tc / rad
    ex = cx - rad * math.cos(ph)
    ey = cy - rad * math.sin(ph)
    return fl[j, _S0] + tc, lat, ex * ex + ey * ey, tc, True


@numba.njit(cache=True, inline="always")
def _signed_sqrt(d2, lat):  # pragma: no cover
    """``sqrt(d2)`` with the sign of ``lat``: a lateral offset measured to a segment's end."""
    return math.sqrt(d2) if lat >= 0.0 else -math.sqrt(d2)


@numba.njit(cache=True)
def _locate_kernel(x, y, grid, ptr, segs, fl, it, out_lane, out_s, out_lat):  # pragma: no cover
    """Lanes whose surface contains (x, y); writes lane numbers, s and lat; returns the count."""
    ix = int(math.floor((x - grid[0]) * grid[2]))
    iy = int(math.floor((y - grid[1]) * grid[2]))
    nx = int(grid[3])
    ny = int(grid[4])
    if ix < 0 or iy < 0 or ix >= nx or iy >= ny:
        return 0
    c = iy * nx + ix
    n = 0
    found = -1
    cap = out_lane.shape[0]
    for k in range(ptr[c], ptr[c + 1]):
        j = segs[k]
        ln = it[j, _LANE]
        if ln == found and it[j, _ARC] != _CHORD:
            continue  # straight pieces and arcs of a lane partition its surface: one hit at most
        h = fl[j, _HW]
        if it[j, _ARC] == 1:
            # exact annulus sector of a circular lane
            t, lat, _, _ = _arc_local(x, y, j, fl)
            lo = -END_TOLERANCE if it[j, _FIRST] == 1 else -1e-9
            hi = fl[j, _SLEN] + (END_TOLERANCE if it[j, _LAST] == 1 else 1e-9)
            if t >= lo and t <= hi and abs(lat) <= h:
                if n < cap:
                    out_lane[n] = ln
                    out_s[n] = max(0.0, min(fl[j, _S0] + t, fl[j, _S0] + fl[j, _SLEN]))
                    out_lat[n] = lat
                    n += 1
                    found = ln
            continue
        t, lat, dx, dy = _straight_local(x, y, j, fl)
        inside = False
        s = 0.0
        lo = -END_TOLERANCE if it[j, _FIRST] == 1 else -1e-9
        hi = fl[j, _LEN] + (END_TOLERANCE if it[j, _LAST] == 1 else 1e-9)
        if t >= lo and t <= hi and abs(lat) <= h:
            inside = True
            s = fl[j, _S0] + max(0.0, min(t, fl[j, _LEN])) * fl[j, _SCALE]
        elif it[j, _FIRST] == 0 and t < 0.0:
            # outer side of a bend: the wedge between this segment and the previous one
            d2 = dx * dx + dy * dy
            q = j - 1
            t_prev = (x - fl[q, _AX]) * fl[q, _UX] + (y - fl[q, _AY]) * fl[q, _UY]
            if d2 <= h * h and t_prev > fl[q, _LEN]:
                inside = True
                s = fl[j, _S0]
                lat = _signed_sqrt(d2, lat)
        if inside and ln == found:
            # chords of a sampled curve overlap on the inner side of a bend: keep the nearest
            if abs(lat) < abs(out_lat[n - 1]):
                out_s[n - 1] = s
                out_lat[n - 1] = lat
        elif inside and n < cap:
            out_lane[n] = ln
            out_s[n] = s
            out_lat[n] = lat
            n += 1
            found = ln
    return n


@numba.njit(cache=True)
def _near_kernel(x, y, k0, k1, segs, fl, it, out_lane, out_s, out_lat, out_d):  # pragma: no cover
    """Per lane among segments segs[k0:k1] (grouped by lane): projection with extended ends.

    The lateral coordinate is measured from the nearest segment (its line when the foot falls on
    it, the vertex distance otherwise); before the first and after the last segment the lane is
    extended straight, as highway-env's ``StraightLane`` does. ``out_d`` gets highway-env's
    ``AbstractLane.distance``: ``|lat| + max(s - length, 0) + max(-s, 0)``. Returns the lane count.
    """
    n = -1
    cur = -1
    best = 1e300
    cap = out_lane.shape[0]
    for k in range(k0, k1):
        j = segs[k]
        ln = it[j, _LANE]
        if ln != cur:
            if n + 1 >= cap:
                break
            n += 1
            cur = ln
            best = 1e300
            out_lane[n] = ln
        if it[j, _ARC] == 1:
            s, lat, d2, _, clamped = _arc_project(x, y, j, fl, it)
            if d2 < best:
                best = d2
                out_s[n] = s
                out_lat[n] = _signed_sqrt(d2, lat) if clamped else lat
            continue
        # The straight projection is written out here and in _closest_kernel, not an inline helper
        # like _arc_project: with one (inlined, no call left in the machine code) this loop ran
        # 1.1-2.2x slower in paired old/new timings (median 2.18 on Town06's off-road points) for
        # the same arithmetic; written out, lat and s are computed only for an improvement.
        dx = x - fl[j, _AX]
        dy = y - fl[j, _AY]
        ux = fl[j, _UX]
        uy = fl[j, _UY]
        t = dx * ux + dy * uy
        seg_len = fl[j, _LEN]
        tc = t
        if tc < 0.0 and it[j, _FIRST] == 0:
            tc = 0.0
        if tc > seg_len and it[j, _LAST] == 0:
            tc = seg_len
        px = dx - tc * ux
        py = dy - tc * uy
        d2 = px * px + py * py
        if d2 < best:
            best = d2
            lat = ux * dy - uy * dx
            if tc != t:
                lat = _signed_sqrt(d2, lat)
            out_s[n] = fl[j, _S0] + tc * fl[j, _SCALE]
            out_lat[n] = lat
    count = n + 1
    for m in range(count):
        ln = out_lane[m]
        s = out_s[m]
        d = abs(out_lat[m])
        if s < 0.0:
            d += -s
        out_d[m] = d
    return count


@numba.njit(cache=True)
def _closest_kernel(x, y, heading, use_heading, grid, ptr, segs, fl, it, lengths, margin):  # pragma: no cover
    """Lane number minimising highway-env's lane distance, searching grid rings outwards."""
    nx = int(grid[3])
    ny = int(grid[4])
    cell = 1.0 / grid[2]
    cx0 = int(math.floor((x - grid[0]) * grid[2]))
    cy0 = int(math.floor((y - grid[1]) * grid[2]))
    best = 1e300
    best_lane = -1
    max_ring = max(nx, ny) + abs(cx0) + abs(cy0)
    for ring in range(max_ring + 1):
        for iy in range(cy0 - ring, cy0 + ring + 1):
            if iy < 0 or iy >= ny:
                continue
            on_edge_y = iy == cy0 - ring or iy == cy0 + ring
            step = 1 if on_edge_y else 2 * ring
            ix = cx0 - ring
            while ix <= cx0 + ring:
                if 0 <= ix < nx:
                    c = iy * nx + ix
                    for k in range(ptr[c], ptr[c + 1]):
                        j = segs[k]
                        ln = it[j, _LANE]
                        if it[j, _ARC] == 1:
                            s, lat, d2, tc, clamped = _arc_project(x, y, j, fl, it)
                            d = math.sqrt(d2) if clamped else abs(lat)
                        else:
                            # written out, as in _near_kernel (why: there); here the helpers
                            # cost 1.24x on Town06's off-road points (paired timings)
                            dx = x - fl[j, _AX]
                            dy = y - fl[j, _AY]
                            ux = fl[j, _UX]
                            uy = fl[j, _UY]
                            t = dx * ux + dy * uy
                            tc = t
                            if tc < 0.0 and it[j, _FIRST] == 0:
                                tc = 0.0
                            if tc > fl[j, _LEN] and it[j, _LAST] == 0:
                                tc = fl[j, _LEN]
                            if tc == t:
                                d = abs(ux * dy - uy * dx)
                            else:
                                px = dx - tc * ux
                                py = dy - tc * uy
                                d = math.sqrt(px * px + py * py)
                            s = fl[j, _S0] + tc * fl[j, _SCALE]
                        if s < 0.0:
                            d += -s
                        if s > lengths[ln]:
                            d += s - lengths[ln]
                        if use_heading:
                            if it[j, _ARC] == 1:
                                h = fl[j, _PHI] + fl[j, _DIR] * (tc / fl[j, _R] + 0.5 * math.pi)
                            else:
                                h = math.atan2(fl[j, _UY], fl[j, _UX])
                            e = heading - h
                            e = _wrap_jit(e)
                            d += abs(e)
                        if d < best:
                            best = d
                            best_lane = ln
                ix += step if step > 0 else 1
        if best_lane >= 0 and best <= ring * cell + margin:
            break
    return best_lane


class LaneIndex:
    """Uniform-grid index over sampled lane centre lines.

    Args:
        lane_ids: the lanes, in a fixed order (lane number = position in this list).
        lanes: the matching highway-env lanes.
        cell: grid cell size, metres.
        near_margin: extra reach of the closest-lane grid, metres: a lane whose centre line passes
            within this distance of a point is always among that point's candidates.
    """

    def __init__(
        self,
        lane_ids: Sequence[LaneId],
        lanes: Sequence[AbstractLane],
        cell: float = 10.0,
        near_margin: float = 6.0,
    ) -> None:
        self.lane_ids: tuple[LaneId, ...] = tuple(lane_ids)
        self.number: dict[LaneId, int] = {lid: i for i, lid in enumerate(self.lane_ids)}
        self.lanes: tuple[AbstractLane, ...] = tuple(lanes)
        self.cell = float(cell)
        self.near_margin = float(near_margin)
        self.lengths = np.array([float(lane.length) for lane in self.lanes])
        self.centrelines: list[np.ndarray] = []
        rows_f, rows_i = [], []
        for n, lane in enumerate(self.lanes):
            pts, half = _centreline_and_half_widths(lane)
            self.centrelines.append(pts)
            d = np.diff(pts, axis=0)
            seg_len = np.hypot(d[:, 0], d[:, 1])
            keep = seg_len > 1e-9
            pts_a, d, seg_len, half = pts[:-1][keep], d[keep], seg_len[keep], half[keep]
            poly_len = float(seg_len.sum())
            scale = float(lane.length) / poly_len if poly_len > 0 else 1.0
            s0 = np.concatenate([[0.0], np.cumsum(seg_len)[:-1]]) * scale
            m = len(seg_len)
            f = np.zeros((m, _NF))
            f[:, _AX], f[:, _AY] = pts_a[:, 0], pts_a[:, 1]
            f[:, _UX], f[:, _UY] = d[:, 0] / seg_len, d[:, 1] / seg_len
            f[:, _LEN] = seg_len
            f[:, _HW] = half
            f[:, _S0] = s0
            f[:, _SCALE] = scale
            i = np.zeros((m, 4), dtype=np.int64)
            i[:, _LANE] = n
            i[0, _FIRST] = 1
            i[-1, _LAST] = 1
            if isinstance(lane, CircularLane):
                i[:, _ARC] = 1
                f[:, _CX], f[:, _CY] = lane.center[0], lane.center[1]
                f[:, _R] = lane.radius
                f[:, _DIR] = float(lane.direction)
                s_edges = np.linspace(0.0, float(lane.length), len(pts))[:-1][keep]
                f[:, _S0] = s_edges
                f[:, _SLEN] = np.diff(np.append(s_edges, float(lane.length)))
                f[:, _PHI] = lane.start_phase + lane.direction * s_edges / lane.radius
            elif type(lane) is not StraightLane:
                i[:, _ARC] = _CHORD  # chords overlap on a bend's inner side: locate keeps the nearest
            rows_f.append(f)
            rows_i.append(i)
        self._fl = np.ascontiguousarray(np.concatenate(rows_f))
        self._it = np.ascontiguousarray(np.concatenate(rows_i))
        fl = self._fl
        bx = np.concatenate([fl[:, _AX], fl[:, _AX] + fl[:, _UX] * fl[:, _LEN]])
        by = np.concatenate([fl[:, _AY], fl[:, _AY] + fl[:, _UY] * fl[:, _LEN]])
        pad = float(fl[:, _HW].max()) + self.near_margin + cell
        x0, y0 = float(bx.min()) - pad, float(by.min()) - pad
        nx = int(math.ceil((float(bx.max()) + pad - x0) / cell))
        ny = int(math.ceil((float(by.max()) + pad - y0) / cell))
        self._grid = np.array([x0, y0, 1.0 / cell, nx, ny], dtype=np.float64)
        self._surf_ptr, self._surf_segs = self._bucket(0.0)
        self._near_ptr, self._near_segs = self._bucket(self.near_margin)
        cap = len(self.lane_ids)
        self._buf_lane = np.zeros(cap, dtype=np.int64)
        self._buf_s = np.zeros(cap)
        self._buf_lat = np.zeros(cap)
        self._buf_d = np.zeros(cap)
        self._all = np.arange(len(fl), dtype=np.int64)
        self._lane_ptr = np.searchsorted(self._it[:, _LANE], np.arange(len(self.lane_ids) + 1))

    def _bucket(self, margin: float) -> tuple[np.ndarray, np.ndarray]:
        """CSR table cell -> segment numbers whose box (grown by half width + margin) meets the cell."""
        fl = self._fl
        x0, y0, inv, nx, ny = self._grid
        nx, ny = int(nx), int(ny)
        ex = fl[:, _AX] + fl[:, _UX] * fl[:, _LEN]
        ey = fl[:, _AY] + fl[:, _UY] * fl[:, _LEN]
        grow = fl[:, _HW] + margin + END_TOLERANCE + 1e-6
        ix0 = np.floor((np.minimum(fl[:, _AX], ex) - grow - x0) * inv).astype(np.int64)
        ix1 = np.floor((np.maximum(fl[:, _AX], ex) + grow - x0) * inv).astype(np.int64)
        iy0 = np.floor((np.minimum(fl[:, _AY], ey) - grow - y0) * inv).astype(np.int64)
        iy1 = np.floor((np.maximum(fl[:, _AY], ey) + grow - y0) * inv).astype(np.int64)
        wx = ix1 - ix0 + 1
        wy = iy1 - iy0 + 1
        counts = wx * wy
        seg = np.repeat(np.arange(len(fl)), counts)
        start = np.repeat(np.cumsum(counts) - counts, counts)
        local = np.arange(int(counts.sum())) - start
        cx = ix0[seg] + local % wx[seg]
        cy = iy0[seg] + local // wx[seg]
        cells = cy * nx + cx
        order = np.lexsort((seg, cells))
        cells, seg = cells[order], seg[order]
        ptr = np.searchsorted(cells, np.arange(nx * ny + 1)).astype(np.int64)
        return ptr, np.ascontiguousarray(seg.astype(np.int64))

    # ---- queries ---------------------------------------------------------------------------
    def _locate_into_buffers(self, x: float, y: float) -> int:
        """Run the look-up kernel; the first n entries of the ``_buf_*`` arrays hold its hits."""
        return _locate_kernel(
            float(x), float(y), self._grid, self._surf_ptr, self._surf_segs, self._fl, self._it,
            self._buf_lane, self._buf_s, self._buf_lat,
        )

    def locate(self, x: float, y: float) -> list[tuple[LaneId, float, float]]:
        """Lanes whose surface contains the point, with the point's lane coordinates.

        Args:
            x: east coordinate, metres.
            y: north coordinate, metres.

        Returns:
            ``(lane_id, s, lat)`` for every lane with ``0 <= s <= length`` and
            ``|lat| <= width / 2`` (lat positive to the left of the lane direction), metres.
        """
        n = self._locate_into_buffers(x, y)
        ids = self.lane_ids
        return [(ids[self._buf_lane[k]], float(self._buf_s[k]), float(self._buf_lat[k])) for k in range(n)]

    def lanes_at(self, x: float, y: float) -> list[LaneId]:
        """Lanes whose surface contains the point (x, y), metres."""
        n = self._locate_into_buffers(x, y)
        ids = self.lane_ids
        buf = self._buf_lane
        return [ids[buf[k]] for k in range(n)]

    def closest_lane(self, x: float, y: float, heading: float | None = None) -> LaneId:
        """The lane closest to a point, as highway-env's ``RoadNetwork.get_closest_lane_index``.

        The distance is highway-env's ``|lat| + max(s - length, 0) + max(-s, 0)`` plus, when a
        heading is given, ``|wrap(heading - lane heading at s)|`` (weight 1 rad per metre).

        Args:
            x: east coordinate, metres.
            y: north coordinate, metres.
            heading: optional heading, radians.

        Returns:
            The lane id with the smallest distance. The search visits grid cells in rings around
            the point and stops as soon as no unvisited lane can be closer.
        """
        ln = _closest_kernel(
            float(x),
            float(y),
            0.0 if heading is None else float(heading),
            heading is not None,
            self._grid,
            self._near_ptr,
            self._near_segs,
            self._fl,
            self._it,
            self.lengths,
            self.near_margin,
        )
        if ln < 0:
            raise ValueError("the town has no lanes")
        return self.lane_ids[ln]

    def lane_coordinates(self, lane_id: LaneId, x: float, y: float) -> tuple[float, float]:
        """Lane coordinates (s, lat) of a point w.r.t. one lane, metres (ends extended straight)."""
        try:
            n = self.number[lane_id]
        except KeyError:
            raise KeyError(f"no lane {lane_id!r} in this lane index") from None
        rows = self._lane_rows(n)
        _near_kernel(
            float(x),
            float(y),
            0,
            len(rows),
            rows,
            self._fl,
            self._it,
            self._buf_lane,
            self._buf_s,
            self._buf_lat,
            self._buf_d,
        )
        return float(self._buf_s[0]), float(self._buf_lat[0])

    def _lane_rows(self, n: int) -> np.ndarray:
        return self._all[self._lane_ptr[n] : self._lane_ptr[n + 1]]


def _centreline_and_half_widths(lane: AbstractLane) -> tuple[np.ndarray, np.ndarray]:
    """Centre-line vertices ``(N, 2)`` and the half width of each of the ``N - 1`` segments, metres.

    A lane class with a varying width (``town_gym.towns.opendrive.lanes.SampledLane``) provides
    ``samples() -> (points, widths)``: its own polyline and the width at each vertex; a segment's
    half width is then the mean of its ends' (a width change of 0.5 m over a 0.5 m segment is
    off by at most 0.125 m at its middle; OpenDRIVE tapers change far more slowly). Other lanes
    have a constant width.
    """
    samples = getattr(lane, "samples", None)
    if callable(samples):
        pts, widths = samples()
        return pts, 0.25 * (widths[:-1] + widths[1:])
    pts = _sample_centreline(lane)
    return pts, np.full(len(pts) - 1, 0.5 * float(lane.width_at(0.0)))


def _sample_centreline(lane: AbstractLane) -> np.ndarray:
    """Centre-line samples: straight pieces of <= 5 m for straight lanes, <= 0.5 m chords otherwise."""
    length = float(lane.length)
    exact_straight = isinstance(lane, StraightLane) and not isinstance(lane, SineLane)
    spacing = _STRAIGHT_PIECE if exact_straight else _CURVE_SPACING
    n = max(2, int(math.ceil(length / spacing)) + 1)
    s = np.linspace(0.0, length, n)
    return np.array([lane.position(float(si), 0.0) for si in s], dtype=np.float64)
