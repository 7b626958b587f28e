"""Reference-line evaluation and lane lateral offsets of OpenDRIVE roads (vectorised numpy).

A road's reference line is a chain of ``line`` and ``arc`` records. At reference-line position
``s`` it has a point ``(x, y)``, a heading ``hdg`` (radians counter-clockwise from +x) and a
curvature ``k`` (1/m, positive turning left). A point at lateral offset ``t`` (metres, positive
to the left of increasing s, OpenDRIVE's convention and ours) is ``(x, y) + t (-sin hdg, cos hdg)``.

Lateral offsets of lane boundaries in a lane section: the centre lane (id 0) lies at
``t0(s) = laneOffset(s)``; the outer edge of left lane ``i`` at ``t0 + sum_{j<=i} width_j`` and of
right lane ``-i`` at ``t0 - sum_{j<=i} width_j``, each width a cubic in ``s - section start -
sOffset`` (:func:`lane_edges`).

The tangent of an offset curve ``p(s) + t(s) n(s)`` is ``(1 - k t) T + t' N``, so its heading is
``hdg + atan2(t', 1 - k t)`` (:func:`offset_heading`) and its arc length grows at
``hypot(1 - k t, t')`` per metre of s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from town_gym.towns.opendrive.parser import Geometry, LaneSection, Poly3, Road

MAX_STEP = 0.5  # metres of reference s between samples of a sampled lane (chord error < 4 mm at r = 8 m)


def poly_set(records: Sequence[Poly3], s: np.ndarray, origin: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Evaluate a piecewise cubic (OpenDRIVE records, each valid from its ``s`` to the next one's).

    Args:
        records: the records sorted by ``s`` (an empty list is the zero function).
        s: positions, metres.
        origin: added to every record's ``s`` (the section start for lane widths), metres.

    Returns:
        ``(value, slope)`` arrays of the shape of ``s`` (metres, metres per metre). Before the
        first record the first one is used, as CARLA's parser does.
    """
    s = np.asarray(s, dtype=np.float64)
    if not records:
        return np.zeros_like(s), np.zeros_like(s)
    starts = np.array([r.s for r in records]) + origin
    coef = np.array([[r.a, r.b, r.c, r.d] for r in records])
    k = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(records) - 1)
    ds = s - starts[k]
    a, b, c, d = coef[k].T
    return a + ds * (b + ds * (c + ds * d)), b + ds * (2.0 * c + 3.0 * ds * d)


def reference_line(geometries: Sequence[Geometry], s: np.ndarray) -> tuple[np.ndarray, ...]:
    """Points, headings and curvatures of a reference line at positions s.

    Args:
        geometries: the plan-view records sorted by ``s``.
        s: positions on the reference line, metres (clipped to the records' range).

    Returns:
        ``(x, y, hdg, curvature)`` arrays, metres, radians, 1/m.
    """
    s = np.asarray(s, dtype=np.float64)
    starts = np.array([g.s for g in geometries])
    k = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(geometries) - 1)
    g = geometries
    x0 = np.array([e.x for e in g])[k]
    y0 = np.array([e.y for e in g])[k]
    h0 = np.array([e.hdg for e in g])[k]
    cur = np.array([e.curvature if e.kind == "arc" else 0.0 for e in g])[k]
    length = np.array([e.length for e in g])[k]
    ds = np.clip(s - starts[k], 0.0, length)
    h = h0 + cur * ds
    straight = np.abs(cur) < 1e-12
    safe = np.where(straight, 1.0, cur)
    # chord formulas of the arc; the line is their limit k -> 0
    x = np.where(straight, x0 + ds * np.cos(h0), x0 + (np.sin(h) - np.sin(h0)) / safe)
    y = np.where(straight, y0 + ds * np.sin(h0), y0 - (np.cos(h) - np.cos(h0)) / safe)
    return x, y, h, cur


def lane_edges(road: Road, k: int, s: np.ndarray) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Lateral offsets of every lane's inner and outer edge in lane section ``k``.

    Args:
        road: the road.
        k: lane-section index.
        s: reference-line positions inside the section, metres.

    Returns:
        ``{lane_id: (t_inner, t_outer)}`` in metres (positive left of the reference line) and, under
        the key ``0``, ``(t0, t0)`` the centre lane.
    """
    return {lid: (v[0], v[1]) for lid, v in _edges(road, k, s).items()}


def _edges(road: Road, k: int, s: np.ndarray) -> dict[int, tuple[np.ndarray, ...]]:
    """``{lane_id: (t_inner, t_outer, dt_inner, dt_outer)}`` for section ``k`` (see :func:`lane_edges`)."""
    sec: LaneSection = road.sections[k]
    # a lane offset may jump where the next section starts: the section's end takes the limit
    # from inside the section
    end = road.section_end(k)
    offsets = [p for p in road.lane_offsets if p.s < end - 1e-9] or list(road.lane_offsets[:1])
    t0, dt0 = poly_set(offsets, s)
    out: dict[int, tuple[np.ndarray, ...]] = {0: (t0, t0, dt0, dt0)}
    for side, lanes in ((1.0, sec.left), (-1.0, sec.right)):
        t, dt = t0, dt0
        for lane in lanes:
            w, dw = poly_set(lane.widths, s, origin=sec.s)
            t1, dt1 = t + side * w, dt + side * dw
            out[lane.id] = (t, t1, dt, dt1)
            t, dt = t1, dt1
    return out


def lane_offsets(road: Road, k: int, lane_id: int, s: np.ndarray) -> tuple[np.ndarray, ...]:
    """Centre offset, its slope and the width of one lane at reference positions s.

    Returns:
        ``(t_centre, dt_centre, width)``: metres, metres per metre, metres.
    """
    ti, to, dti, dto = _edges(road, k, s)[lane_id]
    return 0.5 * (ti + to), 0.5 * (dti + dto), np.abs(to - ti)


def offset_points(road: Road, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """World points ``(N, 2)`` at reference positions s and lateral offsets t, metres."""
    x, y, h, _ = reference_line(road.geometries, s)
    return np.column_stack([x - t * np.sin(h), y + t * np.cos(h)])


def offset_heading(road: Road, s: np.ndarray, t: np.ndarray, dt: np.ndarray) -> np.ndarray:
    """Heading of the offset curve ``t(s)`` along increasing s, radians."""
    _, _, h, cur = reference_line(road.geometries, s)
    return h + np.arctan2(dt, 1.0 - cur * t)


def section_samples(road: Road, k: int, max_step: float = MAX_STEP) -> np.ndarray:
    """Reference positions sampling lane section ``k`` with no step longer than ``max_step``.

    The samples hold the section's ends, every plan-view and polynomial breakpoint inside it and
    evenly spaced points between them.

    Args:
        road: the road.
        k: lane-section index.
        max_step: largest step, metres.

    Returns:
        Increasing positions, metres.
    """
    s0, s1 = road.sections[k].s, road.section_end(k)
    sec = road.sections[k]
    breaks = [s0, s1]
    breaks += [g.s for g in road.geometries]
    breaks += [p.s for p in road.lane_offsets]
    for lane in sec.left + sec.right:
        breaks += [sec.s + p.s for p in lane.widths]
    b = np.unique(np.clip(np.array(breaks), s0, s1))
    out = [b[:1]]
    for a, c in zip(b[:-1], b[1:], strict=True):
        n = max(1, int(math.ceil((c - a) / max_step - 1e-9)))
        out.append(np.linspace(a, c, n + 1)[1:])
    return np.concatenate(out)
