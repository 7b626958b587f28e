"""Town03 route table.

Town03 routes: through the roundabout, through the tunnel, roundabout then the five-leg
junction's diagonal, a left turn into the tunnel, a right turn onto the perimeter and its corner,
and a straight through a T junction.

Plain data, validated by :func:`town_gym.routes.load_routes`. Lanes are highway-env
(from, to, index) ids; start is (x, y, heading_deg), goal (x, y), metres.
"""

ROUTES = {
    "R0": {
        "lanes": [
            ("h1>0", "h1>1", 1),
            ("h1>1", "h1>1~RB:e0.1.1", 0),
            ("h1>1~RB:e0.1.1", "RB:e0", 0),
            ("RB:e0", "RB:x2", 1),
            ("RB:x2", "RB:e2", 1),
            ("RB:e2", "RB:x1", 1),
            ("RB:x1", "RB:e1", 1),
            ("RB:e1", "RB:x3", 1),
            ("RB:x3", "RB:x3~v0n>0.1.1", 0),
            ("RB:x3~v0n>0.1.1", "v0n>0", 0),
            ("v0n>0", "v0n>1", 1),
        ],
        "start": (-80.0, -5.25, 0.0),
        "goal": (-4.75, 90.0),
        "tags": ("roundabout", "curve", "left_turn"),
    },
    "R1": {
        "lanes": [
            ("h0a>0", "h0a>1", 1),
            ("h0a>1", "h0t>1", 1),
            ("h0t>1", "h0b>1", 1),
            ("h0b>1", "h1>0", 1),
            ("h1>0", "h1>1", 1),
        ],
        "start": (-167.0, -5.25, 0.0),
        "goal": (-55.0, -5.25),
        "tags": ("straight", "tunnel", "cross_junction"),
    },
    "R2": {
        "lanes": [
            ("v0s>0", "v0s>1", 1),
            ("v0s>1", "v0s>1~RB:e2.1.1", 0),
            ("v0s>1~RB:e2.1.1", "RB:e2", 0),
            ("RB:e2", "RB:x1", 1),
            ("RB:x1", "RB:x1~h2>0.1.1", 0),
            ("RB:x1~h2>0.1.1", "h2>0", 0),
            ("h2>0", "h2>1", 1),
            ("h2>1", "dg>0", 0),
            ("dg>0", "dg>1", 1),
            ("dg>1", "dg>2", 1),
        ],
        "start": (-4.75, -85.0, 90.0),
        "goal": (137.8, -54.07),
        "tags": ("roundabout", "right_turn", "five_leg_junction", "curve"),
    },
    "R3": {
        "lanes": [("v1s>0", "v1s>1", 0), ("v1s>1", "h0b<0", 0), ("h0b<0", "h0t<0", 0), ("h0t<0", "h0a<0", 0)],
        "start": (-98.25, -80.0, 90.0),
        "goal": (-150.0, 1.75),
        "tags": ("left_turn", "cross_junction", "tunnel"),
    },
    "R4": {
        "lanes": [
            ("v2n>0", "v2n>1", 1),
            ("v2n>1", "pne<0", 0),
            ("pne<0", "pne<1", 1),
            ("pne<1", "pne<2", 1),
            ("pne<2", "pne<3", 1),
        ],
        "start": (90.25, 100.0, 90.0),
        "goal": (179.75, 120.0),
        "tags": ("right_turn", "t_junction", "curve"),
    },
    "R5": {
        "lanes": [("ps1>0", "ps1>1", 0), ("ps1>1", "ps2>0", 0), ("ps2>0", "ps2>1", 0)],
        "start": (-80.0, -186.75, 0.0),
        "goal": (55.0, -186.75),
        "tags": ("straight", "t_junction"),
    },
}
