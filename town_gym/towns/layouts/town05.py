"""Town05 (source, domain label 0): a square grid of cross junctions inside a ring highway.

About 470 x 400 m. Four north-south streets (x = -150, -50, 50, 150) cross three east-west roads
(y = -100, 0, 100) at 4-way cross junctions (T and L junctions on the grid's edge). The streets
have 2 lanes per direction, the central avenue (y = 0) 3. A ring highway with 3 lanes per
direction runs around the grid (rounded corners, radius 45 m), walled by barriers on both edges as
on a viaduct, and meets the avenue and the two middle streets at T junctions (the town is flat: the
ring's height is not modelled, its street connections stand for the ramps up to it). A canal runs
north-south at x = 100; the roads cross it on bridges with parapet walls.
"""

from __future__ import annotations

from town_gym.road.town import Surface, Town
from town_gym.towns.layouts.builder import TownBuilder
from town_gym.towns.layouts.geometry import Pen, box

X = (-150.0, -50.0, 50.0, 150.0)  # street columns, metres
Y = (-100.0, 0.0, 100.0)  # east-west rows, metres
RING_X, RING_Y, RING_R = 215.0, 175.0, 45.0  # ring highway half sizes and corner radius, metres
CANAL = (88.0, 112.0)  # canal x range, metres
HW_STREET, HW_AVENUE, HW_RING = 7.0, 10.5, 10.5  # road half widths, metres
CORNER = 8.0  # metres


def _lanes_row(r: int) -> int:
    return 3 if r == 1 else 2


def build() -> Town:
    """Build Town05 (without routes)."""
    b = TownBuilder("Town05", seed=5)
    b.ground.append(Surface("water", box(sum(CANAL) / 2, 0.0, CANAL[1] - CANAL[0], 2 * RING_Y + 60)))
    rows: dict[tuple[int, int], object] = {}
    cols: dict[tuple[int, int], object] = {}
    # east-west roads; forward = eastbound. Segment c joins column c-1 and c (c = 0: from the
    # ring / grid edge, c = 4: to the ring), only the avenue reaches the ring.
    for r, y in enumerate(Y):
        n = _lanes_row(r)
        mouth = HW_STREET + CORNER
        xs = list(X)
        segs = [(xs[c] + mouth, xs[c + 1] - mouth, c + 1) for c in range(3)]
        if r == 1:
            ring_mouth = HW_AVENUE + CORNER
            segs = (
                [(-RING_X + ring_mouth, xs[0] - mouth, 0)] + segs + [(xs[3] + mouth, RING_X - ring_mouth, 4)]
            )
        for x0, x1, c in segs:
            road = b.road(f"r{r}{c}", Pen(x0, y, 0).to_x(x1), n, n)
            rows[(r, c)] = road
            if x0 < CANAL[0] and x1 > CANAL[1]:
                b.wall(road, CANAL[0] - 2 - x0, CANAL[1] + 2 - x0, gap=3.3, height=1.1)
    # north-south streets; forward = northbound. Segment r joins row r-1 and r; the two middle
    # streets continue to the ring (r = 0 from the south ring, r = 3 to the north ring).
    for c, x in enumerate(X):
        spans = []
        for r in range(2):
            y0 = Y[r] + (HW_AVENUE if r == 1 else HW_STREET) + CORNER
            y1 = Y[r + 1] - (HW_AVENUE if r + 1 == 1 else HW_STREET) + 0.0 - CORNER
            spans.append((y0, y1, r + 1))
        if c in (1, 2):
            spans = [(-RING_Y + HW_RING + CORNER, Y[0] - HW_STREET - CORNER, 0)] + spans
            spans += [(Y[2] + HW_STREET + CORNER, RING_Y - HW_RING - CORNER, 3)]
        for y0, y1, r in spans:
            cols[(c, r)] = b.road(f"c{c}{r}", Pen(x, y0, 90).to_y(y1), 2, 2)
    # ring highway, counter-clockwise = forward, split at its six T junctions
    m_av = HW_AVENUE + CORNER
    m_st = HW_STREET + CORNER
    ring = {}
    ring["NE"] = b.road(
        "ringNE",
        Pen(RING_X, m_av, 90).to_y(RING_Y - RING_R).arc(RING_R, 90).to_x(X[2] + m_st),
        3,
        3,
        sidewalk=False,
        barrier=True,
    )
    ring["N"] = b.road(
        "ringN", Pen(X[2] - m_st, RING_Y, 180).to_x(X[1] + m_st), 3, 3, sidewalk=False, barrier=True
    )
    ring["NW"] = b.road(
        "ringNW",
        Pen(X[1] - m_st, RING_Y, 180).to_x(-RING_X + RING_R).arc(RING_R, 90).to_y(m_av),
        3,
        3,
        sidewalk=False,
        barrier=True,
    )
    ring["SW"] = b.road(
        "ringSW",
        Pen(-RING_X, -m_av, 270).to_y(-RING_Y + RING_R).arc(RING_R, 90).to_x(X[1] - m_st),
        3,
        3,
        sidewalk=False,
        barrier=True,
    )
    ring["S"] = b.road(
        "ringS", Pen(X[1] + m_st, -RING_Y, 0).to_x(X[2] - m_st), 3, 3, sidewalk=False, barrier=True
    )
    ring["SE"] = b.road(
        "ringSE",
        Pen(X[2] + m_st, -RING_Y, 0).to_x(RING_X - RING_R).arc(RING_R, 90).to_y(-m_av),
        3,
        3,
        sidewalk=False,
        barrier=True,
    )
    for key in ("NE", "SE"):
        road = ring[key]
        # the ring's straight along y = +-RING_Y crosses the canal: bridge walls
        s_c = (
            (RING_Y - RING_R - m_av) + RING_R * 1.5707963267948966 + (RING_X - RING_R - CANAL[1])
            if key == "NE"
            else (CANAL[0] - X[2] - m_st)
        )
        b.wall(road, s_c - 2, s_c + (CANAL[1] - CANAL[0]) + 2, gap=1.0, height=1.1)
    # grid junctions
    for c in range(4):
        for r in range(3):
            legs = []
            west = rows.get((r, c))
            east = rows.get((r, c + 1))
            south = cols.get((c, r))
            north = cols.get((c, r + 1))
            if west is not None:
                legs.append((west, "B"))
            if east is not None:
                legs.append((east, "A"))
            if south is not None:
                legs.append((south, "B"))
            if north is not None:
                legs.append((north, "A"))
            b.junction(f"J{c}{r}", legs)
    # ring T junctions
    b.junction("TE", [(ring["SE"], "B"), (ring["NE"], "A"), (rows[(1, 4)], "B")], stop_lines=True)
    b.junction("TW", [(ring["NW"], "B"), (ring["SW"], "A"), (rows[(1, 0)], "A")])
    b.junction("TN2", [(ring["NE"], "B"), (ring["N"], "A"), (cols[(2, 3)], "B")])
    b.junction("TN1", [(ring["N"], "B"), (ring["NW"], "A"), (cols[(1, 3)], "B")])
    b.junction("TS1", [(ring["SW"], "B"), (ring["S"], "A"), (cols[(1, 0)], "A")])
    b.junction("TS2", [(ring["S"], "B"), (ring["SE"], "A"), (cols[(2, 0)], "A")])
    b.fill_buildings((-RING_X + 12, -RING_Y + 12, RING_X - 12, RING_Y - 12), heights=(8.0, 45.0))
    return b.build(0, __doc__.splitlines()[0])
