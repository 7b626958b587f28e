"""Town04 (held-out): a figure-8 highway with an overpass, slip roads and a small town.

About 900 x 650 m. A figure-8 highway loop with 4 lanes per direction (4 m median with barrier):
two diagonals crossing at the origin (the south-east to north-west one on a deck over the other,
with pillars) and two 270 deg lobes of radius 180 m. Inside the V north of the crossing, a curved
exit slip road leaves the south-west-bound carriageway from an auxiliary lane and an entrance slip
road merges into the north-west-bound one; both run north to a five-leg junction on the south edge
of a small town of 1-lane streets (one lane per direction) in a 5 x 3 grid.
"""

from __future__ import annotations

import math

import numpy as np

from town_gym.road.town import Structure, Town
from town_gym.towns.layouts.builder import TownBuilder
from town_gym.towns.layouts.geometry import CORNER_RADIUS, LANE_WIDTH, Pen, box

R_LOBE = 180.0  # lobe radius (reference line), metres
A = R_LOBE / math.sqrt(2.0)  # the diagonals run from (-A, -A) to (A, A) and (A, -A) to (-A, A)
HALF_DIAG = R_LOBE  # half length of a diagonal = A * sqrt(2), metres
MED = 4.0  # highway median, metres
HW_H = MED / 2 + 4 * LANE_WIDTH  # highway half width, metres
T_RAMP = 130.0  # distance from the crossing where the slip roads leave / join, metres
R_RAMP = 40.0  # slip road curve radius (reference line), metres
DECK_H = 6.0  # underside of the overpass deck, metres
XS = (-200.0, -100.0, 0.0, 100.0, 200.0)  # town streets x, metres
YS = (230.0, 320.0, 410.0)  # town streets y, metres
HW_T = LANE_WIDTH  # 1+1-lane street half width, metres
M_T = HW_T + CORNER_RADIUS  # town junction mouths, metres


def build() -> Town:
    """Build Town04 (without routes)."""
    b = TownBuilder("Town04", seed=4)
    hw_kw = dict(sidewalk=False, barrier=True, median_barrier=True, median=MED)
    cross = (HALF_DIAG - HW_H - 1.0, HALF_DIAG + HW_H + 1.0)  # along a diagonal, over / under the other
    ground = (HALF_DIAG - HW_H, HALF_DIAG + HW_H)
    # ---- figure-8, forward = the traversal: D1 north-east, east lobe clockwise, D2 north-west,
    # west lobe counter-clockwise. D1 is split where the exit slip road's auxiliary lane starts,
    # D2 where the entrance slip road's auxiliary lane starts.
    trim = 16.0  # metres of barrier left out where a slip road runs beside the carriageway
    d1a = b.road(
        "d1a",
        Pen(-A, -A, 45).line(HALF_DIAG + T_RAMP),
        4,
        4,
        barrier_gaps=[cross],
        barrier_trim={1: (0.0, trim)},
        **hw_kw,
    )
    d1b = b.continue_road(
        d1a,
        "d1b",
        Pen(T_RAMP / math.sqrt(2), T_RAMP / math.sqrt(2), 45).line(HALF_DIAG - T_RAMP),
        4,
        5,
        **hw_kw,
    )
    # the lobes' outer barriers start 1 m after the joints, clear of the auxiliary lanes' ends
    east = b.continue_road(
        d1b, "le", Pen(A, A, 45).arc(R_LOBE, -270), 4, 4, barrier_trim={1: (1.0, 0.0)}, **hw_kw
    )
    d2a = b.continue_road(
        east,
        "d2a",
        Pen(A, -A, 135).line(HALF_DIAG + T_RAMP),
        4,
        4,
        barrier_gaps=[cross],
        barrier_trim={-1: (0.0, trim)},
        no_surface=[ground],
        **hw_kw,
    )
    t = T_RAMP / math.sqrt(2)
    d2b = b.continue_road(d2a, "d2b", Pen(-t, t, 135).line(HALF_DIAG - T_RAMP), 5, 4, **hw_kw)
    b.road(
        "lw",
        Pen(-A, A, 135).arc(R_LOBE, 270),
        4,
        4,
        attach_a=(d2b, "B"),
        attach_b=(d1a, "A"),
        barrier_trim={-1: (1.0, 0.0)},
        **hw_kw,
    )
    # overpass deck over D1 and its pillars (outside both roads, under the deck's overhang)
    b.ceiling(d2a, cross[0] - 2.0, cross[1] + 2.0, DECK_H, extra=3.0)
    u1 = np.array([math.cos(math.pi / 4), math.sin(math.pi / 4)])
    n1 = np.array([-u1[1], u1[0]])
    for al in (-18.5, 18.5):
        for be in (-18.0, 18.0):
            p = al * u1 + be * n1
            b.structures.append(Structure("pillar", box(p[0], p[1], 1.0, 1.0, math.pi / 4), DECK_H))
    # ---- slip roads (one lane, reference line = left edge)
    c45 = 1.0 / math.sqrt(2.0)
    ref_off = HW_H  # left edge of an auxiliary lane = outer edge of the 4-lane carriageway
    y_mouth = YS[0] - HW_T - CORNER_RADIUS
    x_exit = (T_RAMP - ref_off) * c45  # where the exit slip road leaves D1 (reference line)
    y_exit = (T_RAMP + ref_off) * c45
    exit_pen = Pen(x_exit, y_exit, 225).arc(R_RAMP, -135)
    exit_pen.to_y(y_mouth)
    ramp_kw = dict(sidewalk=False, barrier=True, barrier_sides=(-1,))
    x_top_exit = exit_pen.x
    ex = b.road("sx", exit_pen, 1, 0, fwd_from=b.node_bwd_start(d1a), **ramp_kw)
    # entrance: mirror image, driven the other way (south, then right into D2's auxiliary lane)
    ent_pen = Pen(-x_top_exit, y_mouth, 270).to_y(_arc_top(y_exit))
    ent_pen.arc(R_RAMP, -135)
    en = b.road("sn", ent_pen, 1, 0, fwd_to=b.node_fwd_end(d2a), **ramp_kw)
    # ---- the small town: 1+1-lane streets, forward = east / north
    rows: dict[tuple[int, int], object] = {}
    cols: dict[tuple[int, int], object] = {}
    m_tj = abs(x_top_exit) + LANE_WIDTH + CORNER_RADIUS  # mouths of the streets at the slip-road junction
    for r, y in enumerate(YS):
        for c in range(len(XS) - 1):
            x0 = XS[c] + (m_tj if (r == 0 and c == 2) else M_T)
            x1 = XS[c + 1] - (m_tj if (r == 0 and c + 1 == 2) else M_T)
            rows[(r, c)] = b.road(f"t{r}{c}", Pen(x0, y, 0).to_x(x1), 1, 1)
    for c, x in enumerate(XS):
        for r in range(len(YS) - 1):
            cols[(c, r)] = b.road(f"u{c}{r}", Pen(x, YS[r] + M_T, 90).to_y(YS[r + 1] - M_T), 1, 1)
    for c in range(len(XS)):
        for r in range(len(YS)):
            legs = []
            if (r, c - 1) in rows:
                legs.append((rows[(r, c - 1)], "B"))
            if (r, c) in rows:
                legs.append((rows[(r, c)], "A"))
            if (c, r - 1) in cols:
                legs.append((cols[(c, r - 1)], "B"))
            if (c, r) in cols:
                legs.append((cols[(c, r)], "A"))
            if r == 0 and c == 2:
                legs += [(ex, "B"), (en, "A")]
            b.junction(f"J{c}{r}", legs)
    b.fill_buildings(
        (XS[0] - 40, YS[0] - 30, XS[-1] + 40, YS[-1] + 40), heights=(5.0, 14.0), max_size=24.0, min_size=7.0
    )
    # farms and warehouses scattered inside the lobes
    b.fill_buildings(
        (-A - R_LOBE + HW_H, -R_LOBE + HW_H, A + R_LOBE - HW_H, R_LOBE - HW_H),
        heights=(4.0, 12.0),
        max_size=30.0,
        min_size=12.0,
        margin=6.0,
        density=0.12,
    )
    return b.build(None, __doc__.splitlines()[0])


def _arc_top(y_exit: float) -> float:
    """Y where the slip roads' 135 deg arcs meet their straight northern parts, metres."""
    c45 = 1.0 / math.sqrt(2.0)
    return y_exit + R_RAMP * c45
