"""Roads of the town builders: a reference line with lanes both ways, and strips along it.

A *road* has a reference line made of straight and circular pieces (G1-continuous) and carries
``n_fwd`` lanes in its drawing direction (to the right of the reference line: right-hand traffic)
and ``n_bwd`` lanes the other way (to the left). Lane 0 of each direction is the inner one, next to
the double yellow line; indices grow to the right of the direction of travel. Lane ids are
highway-env ``(from_node, to_node, index)`` triples:

- forward lanes on piece ``k`` of road ``R``: ``("R>k", "R>k+1", i)``;
- backward lanes: ``("R<j", "R<j+1", i)`` with ``j = K - 1 - k`` (``K`` pieces), so the backward
  carriageway also starts at node ``"R<0"``;
- junction connectors run from an incoming lane's end node to an outgoing lane's start node; a
  connector made of several pieces gets private middle nodes ``"<in>~<out>.<n>.<m>"``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from town_gym.road.town import LaneId
from town_gym.towns.layouts.geometry import LANE_WIDTH, Piece


@dataclass
class Road:
    """A road: reference pieces, lane counts, side furniture.

    Attributes:
        name: short unique name (node names derive from it).
        pieces: the reference line.
        n_fwd: lanes in the drawing direction (right of the reference line).
        n_bwd: lanes against it (left of the reference line).
        median: gap between the directions, metres (0: double yellow on the reference line).
        sidewalk: sidewalks and curbs on both edges.
        barrier: concrete barriers along the edges (highways, ramps).
        barrier_sides: which edges get them: -1 right, +1 left.
        barrier_trim: per side, metres left without barrier at the road's (start, end), where a
            ramp merges or leaves.
        barrier_gaps: arc-length ranges without any barrier (where another road crosses over).
        median_barrier: a barrier in the middle of the median.
        lights: street lights along the sidewalks.
        no_surface: arc-length ranges (s0, s1) where no surface/markings/sidewalk are painted (the
            part of an upper road over a lower one: the ground there belongs to the lower road).
    """

    name: str
    pieces: list[Piece]
    n_fwd: int
    n_bwd: int
    median: float = 0.0
    sidewalk: bool = True
    barrier: bool = False
    barrier_sides: tuple[int, ...] = (-1, 1)
    barrier_trim: dict[int, tuple[float, float]] = field(default_factory=dict)
    barrier_gaps: list[tuple[float, float]] = field(default_factory=list)
    median_barrier: bool = False
    lights: bool = True
    no_surface: list[tuple[float, float]] = field(default_factory=list)
    fwd_from: str | None = None
    fwd_to: str | None = None
    bwd_from: str | None = None
    bwd_to: str | None = None

    def __post_init__(self) -> None:
        self.starts = np.concatenate([[0.0], np.cumsum([p.length for p in self.pieces])])
        self.length = float(self.starts[-1])

    # offsets, left of the reference direction positive
    def off_fwd(self, i: int) -> float:
        """Centre offset of forward lane ``i``, metres."""
        return -(self.median / 2 + (i + 0.5) * LANE_WIDTH)

    def off_bwd(self, i: int) -> float:
        """Centre offset of backward lane ``i``, metres."""
        return self.median / 2 + (i + 0.5) * LANE_WIDTH

    @property
    def right_edge(self) -> float:
        """Offset of the right road edge, metres."""
        return -(self.median / 2 + self.n_fwd * LANE_WIDTH) if self.n_fwd else -self.median / 2

    @property
    def left_edge(self) -> float:
        """Offset of the left road edge, metres."""
        return self.median / 2 + self.n_bwd * LANE_WIDTH if self.n_bwd else self.median / 2

    def fwd_id(self, i: int, k: int) -> LaneId:
        """Id of forward lane ``i`` on piece ``k``."""
        last = len(self.pieces) - 1
        a = self.fwd_from if (k == 0 and self.fwd_from) else f"{self.name}>{k}"
        b = self.fwd_to if (k == last and self.fwd_to) else f"{self.name}>{k + 1}"
        return (a, b, i)

    def bwd_id(self, i: int, k: int) -> LaneId:
        """Id of backward lane ``i`` on piece ``k``."""
        kk = len(self.pieces) - 1 - k
        a = self.bwd_from if (kk == 0 and self.bwd_from) else f"{self.name}<{kk}"
        b = self.bwd_to if (kk == len(self.pieces) - 1 and self.bwd_to) else f"{self.name}<{kk + 1}"
        return (a, b, i)

    def point(self, s: float, off: float = 0.0) -> np.ndarray:
        """Point at arc length ``s`` along the reference line, ``off`` metres to its left."""
        k = int(np.clip(np.searchsorted(self.starts, s, side="right") - 1, 0, len(self.pieces) - 1))
        return self.pieces[k].point(s - self.starts[k], off)

    def heading(self, s: float) -> float:
        """Reference heading at arc length ``s``, radians."""
        k = int(np.clip(np.searchsorted(self.starts, s, side="right") - 1, 0, len(self.pieces) - 1))
        return self.pieces[k].heading_at(s - self.starts[k])

    def sample(self, off: float, s0: float = 0.0, s1: float | None = None, ds: float = 1.0) -> np.ndarray:
        """(N, 2) polyline along the road at offset ``off`` between arc lengths ``s0`` and ``s1``."""
        s1 = self.length if s1 is None else s1
        out = []
        for k, p in enumerate(self.pieces):
            a, b = max(s0, self.starts[k]), min(s1, self.starts[k + 1])
            if b - a <= 1e-9:
                continue
            pts = p.sample(off, a - self.starts[k], b - self.starts[k], ds)
            out.append(pts if not out else pts[1:])
        return np.concatenate(out) if out else np.zeros((0, 2))

    def painted_ranges(self) -> list[tuple[float, float]]:
        """Arc-length ranges where the road's ground (surface, markings, sidewalks) is painted."""
        ranges = [(0.0, self.length)]
        for a, b in sorted(self.no_surface):
            new = []
            for r0, r1 in ranges:
                if b <= r0 or a >= r1:
                    new.append((r0, r1))
                    continue
                if a > r0:
                    new.append((r0, a))
                if b < r1:
                    new.append((b, r1))
            ranges = new
        return [r for r in ranges if r[1] - r[0] > 0.05]


def subtract_ranges(a: float, b: float, gaps: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The parts of [a, b] outside the gaps, dropping pieces shorter than 0.5 m."""
    parts = [(a, b)]
    for g0, g1 in gaps:
        parts = [q for p0, p1 in parts for q in ((p0, min(p1, g0)), (max(p0, g1), p1))]
    return [(p0, p1) for p0, p1 in parts if p1 - p0 > 0.5]


def strip(road: Road, off0: float, off1: float, s0: float = 0.0, s1: float | None = None) -> np.ndarray:
    """Polygon between two offsets of a road over an arc-length range."""
    a = road.sample(off0, s0, s1)
    b = road.sample(off1, s0, s1)
    return np.concatenate([a, b[::-1]])
