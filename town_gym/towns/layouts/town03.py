"""Town03 (held-out): a dense urban town with a roundabout, a five-leg junction and a tunnel.

About 400 x 400 m. A perimeter road (rounded corners) with T junctions frames three north-south
streets (x = -100, -10, 85) and the east-west main street (y = 0). The main street crosses the
west street at a 4-way cross junction, passes a two-lane roundabout at (-10, 0) and reaches a
five-leg junction at (85, 0), whose fifth leg runs south-east as a diagonal street and bends east
to the perimeter. West of the cross junction the main street runs through a 30 m tunnel (walls and
roof). All streets have 2 lanes per direction, sidewalks, curbs and street lights.
"""

from __future__ import annotations

import math

from town_gym.road.town import Town
from town_gym.towns.layouts.builder import TownBuilder
from town_gym.towns.layouts.geometry import CORNER_RADIUS, LANE_WIDTH, Pen

P = 185.0  # perimeter road half size, metres
P_R = 30.0  # perimeter corner radius, metres
HW = 2 * LANE_WIDTH  # street half width, metres
M = HW + CORNER_RADIUS  # mouth distance at right-angle junctions, metres
X_CROSS, X_RB, X_5 = -100.0, -10.0, 85.0  # cross junction, roundabout, five-leg junction x, metres
RB_ISLAND = 16.0  # roundabout island radius, metres
RB_MOUTH = 32.0  # roundabout leg mouths from its centre, metres
M_ACUTE = (HW + CORNER_RADIUS) / math.tan(math.radians(22.5))  # legs 45 deg apart, metres
TUNNEL = (-160.0, -130.0)  # tunnel x range, metres
TUNNEL_H = 5.0  # tunnel roof height, metres
R_DIAG = 40.0  # the diagonal's bend radius, metres


def build() -> Town:
    """Build Town03 (without routes)."""
    b = TownBuilder("Town03", seed=3)
    r = b.road
    # ---- main street (y = 0), forward = eastbound
    h0a = r("h0a", Pen(-P + M, 0, 0).to_x(TUNNEL[0]), 2, 2)
    h0t = b.continue_road(h0a, "h0t", Pen(TUNNEL[0], 0, 0).to_x(TUNNEL[1]), 2, 2, sidewalk=False)
    h0b = b.continue_road(h0t, "h0b", Pen(TUNNEL[1], 0, 0).to_x(X_CROSS - M), 2, 2)
    b.wall(h0t, 0.0, h0t.length, kind="tunnel_wall", height=TUNNEL_H, gap=0.6, thickness=1.0)
    b.ceiling(h0t, 0.0, h0t.length, TUNNEL_H, extra=1.6)
    h1 = r("h1", Pen(X_CROSS + M, 0, 0).to_x(X_RB - RB_MOUTH), 2, 2)
    h2 = r("h2", Pen(X_RB + RB_MOUTH, 0, 0).to_x(X_5 - M_ACUTE), 2, 2)
    h3 = r("h3", Pen(X_5 + M_ACUTE, 0, 0).to_x(P - M), 2, 2)
    # ---- north-south streets, forward = northbound
    v1s = r("v1s", Pen(X_CROSS, -P + M, 90).to_y(-M), 2, 2)
    v1n = r("v1n", Pen(X_CROSS, M, 90).to_y(P - M), 2, 2)
    v0s = r("v0s", Pen(X_RB, -P + M, 90).to_y(-RB_MOUTH), 2, 2)
    v0n = r("v0n", Pen(X_RB, RB_MOUTH, 90).to_y(P - M), 2, 2)
    v2s = r("v2s", Pen(X_5, -P + M, 90).to_y(-M_ACUTE), 2, 2)
    v2n = r("v2n", Pen(X_5, M, 90).to_y(P - M), 2, 2)
    # ---- the five-leg junction's diagonal: south-east, then bending east to the perimeter
    c45 = math.cos(math.radians(45))
    d0 = (X_5 + M_ACUTE * c45, -M_ACUTE * c45)
    diag = Pen(d0[0], d0[1], -45).line(20.0).arc(R_DIAG, 45)
    diag.to_x(P - M)
    y_diag = diag.y
    dg = r("dg", diag, 2, 2)
    # ---- perimeter, forward = counter-clockwise, split at its T junctions

    pw = r("pw", Pen(-P, -M, 270).to_y(-P + P_R).arc(P_R, 90).to_x(X_CROSS - M), 2, 2)
    ps1 = r("ps1", Pen(X_CROSS + M, -P, 0).to_x(X_RB - M), 2, 2)
    ps2 = r("ps2", Pen(X_RB + M, -P, 0).to_x(X_5 - M), 2, 2)
    pse = r("pse", Pen(X_5 + M, -P, 0).to_x(P - P_R).arc(P_R, 90).to_y(y_diag - M), 2, 2)
    pe1 = r("pe1", Pen(P, y_diag + M, 90).to_y(-M), 2, 2)
    pne = r("pne", Pen(P, M, 90).to_y(P - P_R).arc(P_R, 90).to_x(X_5 + M), 2, 2)
    pn1 = r("pn1", Pen(X_5 - M, P, 180).to_x(X_RB + M), 2, 2)
    pn2 = r("pn2", Pen(X_RB - M, P, 180).to_x(X_CROSS + M), 2, 2)
    pnw = r("pnw", Pen(X_CROSS - M, P, 180).to_x(-P + P_R).arc(P_R, 90).to_y(M), 2, 2)
    # ---- junctions
    b.junction("TW", [(pnw, "B"), (pw, "A"), (h0a, "A")])
    b.junction("TS1", [(pw, "B"), (ps1, "A"), (v1s, "A")])
    b.junction("TS0", [(ps1, "B"), (ps2, "A"), (v0s, "A")])
    b.junction("TS2", [(ps2, "B"), (pse, "A"), (v2s, "A")])
    b.junction("TE1", [(pse, "B"), (pe1, "A"), (dg, "B")])
    b.junction("TE0", [(pe1, "B"), (pne, "A"), (h3, "B")])
    b.junction("TN2", [(pne, "B"), (pn1, "A"), (v2n, "B")])
    b.junction("TN0", [(pn1, "B"), (pn2, "A"), (v0n, "B")])
    b.junction("TN1", [(pn2, "B"), (pnw, "A"), (v1n, "B")])
    b.junction("X", [(h0b, "B"), (h1, "A"), (v1s, "B"), (v1n, "A")])
    b.junction("F", [(h2, "B"), (h3, "A"), (v2s, "B"), (v2n, "A"), (dg, "A")], max_turn_deg=120.0)
    b.roundabout("RB", (X_RB, 0.0), RB_ISLAND, [(h1, "B"), (h2, "A"), (v0s, "B"), (v0n, "A")], gap_deg=35.0)
    b.fill_buildings((-P + 12, -P + 12, P - 12, P - 12), heights=(10.0, 60.0), max_size=34.0)
    return b.build(None, __doc__.splitlines()[0])
