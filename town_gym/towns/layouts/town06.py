"""Town06 (source, domain label 1): long parallel highways with ramps, a Michigan left, turn lanes.

About 1000 x 540 m. Two divided highways run east-west over the whole width: the north one
(y = 240) with 4 lanes per direction and an auxiliary 5th eastbound lane between an entrance and an
exit ramp, the south one (y = -240) with 5 lanes per direction and a 6th westbound lane between an
entrance ramp and an exit-only drop. Between them lies a small local grid: a divided boulevard
(y = 0, 14 m median) whose junction with the north-south street at x = 0 bans left turns; drivers
turn left "Michigan style" by going through, U-turning at a median crossover 50 m on and turning
right back at the junction from a dedicated right-turn lane. Collector roads at y = +-150 carry
the ramps' T junctions.
"""

from __future__ import annotations

from town_gym.road.town import Town
from town_gym.towns.layouts.builder import TownBuilder
from town_gym.towns.layouts.geometry import CORNER_RADIUS as CORNER
from town_gym.towns.layouts.geometry import LANE_WIDTH, Pen

XE = 500.0  # highway half length, metres
YH = 240.0  # highway reference lines, metres
YC = 150.0  # collector roads, metres
XL = 330.0  # local grid half width, metres
MED_H = 4.0  # highway median, metres
MED_B = 14.0  # boulevard median (U-turn radius 12.25 m into the outer lane), metres
R_RAMP = 40.0  # ramp curve radius (reference line), metres
X_CROSS = 60.0  # median crossovers at x = +-X_CROSS, metres
J_CROSS = 10.0  # half length of a crossover opening, metres
HW2 = 2 * LANE_WIDTH  # half width of a 2+2 lane street, metres
HW_B = MED_B / 2 + 2 * LANE_WIDTH  # half width of the boulevard (2 lanes each side), metres


def build() -> Town:
    """Build Town06 (without routes)."""
    b = TownBuilder("Town06", seed=6)
    hw_kw = dict(sidewalk=False, barrier=True, median_barrier=True)
    ramp_kw = dict(sidewalk=False, barrier=True, barrier_sides=(-1,))  # the left side merges
    m_st = HW2 + CORNER  # mouth distance of legs crossing a 2+2 street
    m_ramp = 0.5 * LANE_WIDTH + CORNER  # legs crossing a 1-lane ramp

    # ---- north highway: eastbound aux lane from the entrance (x = XN_IN) to the exit (XN_OUT)
    lane4_n = YH - MED_H / 2 - 4.5 * LANE_WIDTH  # eastbound lane 4 centre
    ref_n = lane4_n + 0.5 * LANE_WIDTH  # a ramp's reference line (its left edge) at the join
    xn_in_t = -148.25  # entrance ramp T on the north collector (lane centre x)
    xn_in = xn_in_t - 0.5 * LANE_WIDTH + R_RAMP
    xn_out = 100.0
    xn_out_t = xn_out + R_RAMP - 0.5 * LANE_WIDTH
    trim = 16.0  # metres of highway edge without barrier where a ramp merges or leaves
    hn0 = b.road(
        "hn0", Pen(-XE, YH, 0).to_x(xn_in), 4, 4, median=MED_H, barrier_trim={-1: (0, trim)}, **hw_kw
    )
    hn1 = b.continue_road(hn0, "hn1", Pen(xn_in, YH, 0).to_x(xn_out), 5, 4, median=MED_H, **hw_kw)
    b.continue_road(
        hn1, "hn2", Pen(xn_out, YH, 0).to_x(XE), 4, 4, median=MED_H, barrier_trim={-1: (trim, 0)}, **hw_kw
    )
    y_mouth_n = YC + HW2 + CORNER
    ramp_n_in = b.road(
        "rnin",
        Pen(xn_in_t - 0.5 * LANE_WIDTH, y_mouth_n, 90).to_y(ref_n - R_RAMP).arc(R_RAMP, -90),
        1,
        0,
        fwd_to=b.node_fwd_end(hn0),
        **ramp_kw,
    )
    ramp_n_out = b.road(
        "rnout",
        Pen(xn_out, ref_n, 0).arc(R_RAMP, -90).to_y(y_mouth_n),
        1,
        0,
        fwd_from=b.node_fwd_end(hn1),
        **ramp_kw,
    )

    # ---- south highway: westbound 6th lane from the entrance (XS_IN) to the exit drop (XS_OUT)
    lane5_s = -YH + MED_H / 2 + 5.5 * LANE_WIDTH  # westbound lane 5 centre
    ref_s = lane5_s - 0.5 * LANE_WIDTH
    xs_in_t = 110.0
    xs_in = xs_in_t + 0.5 * LANE_WIDTH - R_RAMP
    xs_out = -200.0
    xs_out_t = xs_out - R_RAMP + 0.5 * LANE_WIDTH
    hs0 = b.road(
        "hs0", Pen(-XE, -YH, 0).to_x(xs_out), 5, 5, median=MED_H, barrier_trim={1: (0, trim)}, **hw_kw
    )
    hs1 = b.continue_road(hs0, "hs1", Pen(xs_out, -YH, 0).to_x(xs_in), 5, 6, median=MED_H, **hw_kw)
    b.continue_road(
        hs1, "hs2", Pen(xs_in, -YH, 0).to_x(XE), 5, 5, median=MED_H, barrier_trim={1: (trim, 0)}, **hw_kw
    )
    y_mouth_s = -YC - HW2 - CORNER
    ramp_s_in = b.road(
        "rsin",
        Pen(xs_in_t + 0.5 * LANE_WIDTH, y_mouth_s, 270).to_y(ref_s + R_RAMP).arc(R_RAMP, -90),
        1,
        0,
        fwd_to=b.node_bwd_start(hs1),
        **ramp_kw,
    )
    ramp_s_out = b.road(
        "rsout",
        Pen(xs_out, ref_s, 180).arc(R_RAMP, -90).to_y(y_mouth_s),
        1,
        0,
        fwd_from=b.node_bwd_start(hs0),
        **ramp_kw,
    )

    # ---- collectors (y = +-YC), split at their T junctions; forward = eastbound
    def collector(prefix, y, tees):
        xs = [-XL] + [t for t, _ in tees] + [XL]
        half = [m_st] + [m for _, m in tees] + [m_st]
        roads = []
        for k in range(len(xs) - 1):
            x0, x1 = xs[k] + half[k], xs[k + 1] - half[k + 1]
            roads.append(b.road(f"{prefix}{k}", Pen(x0, y, 0).to_x(x1), 2, 2))
        return roads

    cn = collector("cn", YC, [(xn_in_t, m_ramp), (0.0, m_st), (xn_out_t, m_ramp)])
    cs = collector("cs", -YC, [(xs_out_t, m_ramp), (0.0, m_st), (xs_in_t, m_ramp)])

    # ---- boulevard (y = 0), forward = eastbound; right-turn lanes before the junction at x = 0
    m_b = HW2 + CORNER  # boulevard legs at the x = 0 and x = +-XL junctions
    bl0 = b.road("bl0", Pen(-XL + m_st, 0, 0).to_x(-X_CROSS - J_CROSS), 2, 2, median=MED_B)
    bl1 = b.road("bl1", Pen(-X_CROSS + J_CROSS, 0, 0).to_x(-m_b), 3, 2, median=MED_B)
    bl2 = b.road("bl2", Pen(m_b, 0, 0).to_x(X_CROSS - J_CROSS), 2, 3, median=MED_B)
    bl3 = b.road("bl3", Pen(X_CROSS + J_CROSS, 0, 0).to_x(XL - m_st), 2, 2, median=MED_B)
    # ---- north-south streets: x = 0 (forward = northbound), and the grid's east / west ends
    m_bl = HW_B + LANE_WIDTH + CORNER  # street legs at the boulevard (which has a turn lane there)
    s0 = b.road("s0", Pen(0, -YC + m_st, 90).to_y(-m_bl), 2, 2)
    s1 = b.road("s1", Pen(0, m_bl, 90).to_y(YC - m_st), 2, 2)
    ends = {}
    for side, x in (("w", -XL), ("e", XL)):
        ends[side + "0"] = b.road(f"e{side}0", Pen(x, -YC + m_st, 90).to_y(-m_bl), 2, 2)
        ends[side + "1"] = b.road(f"e{side}1", Pen(x, m_bl, 90).to_y(YC - m_st), 2, 2)

    # ---- junctions
    # Michigan junction: no left turns at all
    b.junction("J0", [(bl1, "B"), (bl2, "A"), (s0, "B"), (s1, "A")], turns=("through", "right"))
    # median crossovers: through both ways, and the U-turn from the inner lane into the outer
    # lane of the other direction (leg 0 is the road whose end lies at the opening's near side)
    b.junction("XW", [(bl0, "B"), (bl1, "A")], stop_lines=False, uturns=((1, 0, 2),))
    b.junction("XE", [(bl2, "B"), (bl3, "A")], stop_lines=False, uturns=((0, 0, 2),))
    # grid corners and end T junctions
    b.junction("TW", [(bl0, "A"), (ends["w0"], "B"), (ends["w1"], "A")])
    b.junction("TE", [(bl3, "B"), (ends["e0"], "B"), (ends["e1"], "A")])
    b.junction("CNW", [(cn[0], "A"), (ends["w1"], "B")])
    b.junction("CNE", [(cn[-1], "B"), (ends["e1"], "B")])
    b.junction("CSW", [(cs[0], "A"), (ends["w0"], "A")])
    b.junction("CSE", [(cs[-1], "B"), (ends["e0"], "A")])
    b.junction("TN0", [(cn[1], "B"), (cn[2], "A"), (s1, "B")])
    b.junction("TS0", [(cs[1], "B"), (cs[2], "A"), (s0, "A")])
    b.junction("TNin", [(cn[0], "B"), (cn[1], "A"), (ramp_n_in, "A")])
    b.junction("TNout", [(cn[2], "B"), (cn[3], "A"), (ramp_n_out, "B")])
    b.junction("TSout", [(cs[0], "B"), (cs[1], "A"), (ramp_s_out, "B")])
    b.junction("TSin", [(cs[2], "B"), (cs[3], "A"), (ramp_s_in, "A")])
    b.fill_buildings((-XE + 20, -YH + 30, XE - 20, YH - 30), heights=(6.0, 30.0), density=0.85)
    return b.build(1, __doc__.splitlines()[0])
