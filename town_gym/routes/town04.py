"""Town04 route table.

Town04 routes: a figure-8 lobe, the straight under the overpass, the exit and entrance slip
roads with their turns at the town's edge, and a left and a right turn in the small town.

Plain data, validated by :func:`town_gym.routes.load_routes`. Lanes are highway-env
(from, to, index) ids; start is (x, y, heading_deg), goal (x, y), metres.
"""

ROUTES = {
    "R0": {
        "lanes": [("d1b>1", "le>1", 2), ("le>1", "le>2", 2)],
        "start": (271.6, 168.39, -5.8),
        "goal": (418.39, 42.47),
        "tags": ("curve", "figure8", "highway"),
    },
    "R1": {
        "lanes": [("d1a>0", "d1a>1", 1)],
        "start": (-65.58, -75.84, 45.0),
        "goal": (75.84, 65.58),
        "tags": ("straight", "underpass", "figure8", "highway"),
    },
    "R2": {
        "lanes": [
            ("d1b<0", "d1a<0", 4),
            ("d1a<0", "sx>1", 0),
            ("sx>1", "sx>2", 0),
            ("sx>2", "sx>3", 0),
            ("sx>3", "t02>0", 0),
            ("t02>0", "t02>1", 0),
        ],
        "start": (93.51, 118.62, -135.0),
        "goal": (48.83, 228.25),
        "tags": ("slip_road", "exit_ramp", "curve", "right_turn"),
    },
    "R3": {
        "lanes": [
            ("t01>0", "t01>1", 0),
            ("t01>1", "sn>0", 0),
            ("sn>0", "sn>1", 0),
            ("sn>1", "sn>2", 0),
            ("sn>2", "d2a>1", 0),
            ("d2a>1", "d2b>1", 4),
        ],
        "start": (-48.5, 228.25, 0.0),
        "goal": (-93.51, 118.62),
        "tags": ("slip_road", "entrance_ramp", "right_turn", "curve"),
    },
    "R4": {
        "lanes": [("t11>0", "t11>1", 0), ("t11>1", "u21>0", 0), ("u21>0", "u21>1", 0)],
        "start": (-78.5, 318.25, 0.0),
        "goal": (1.75, 371.5),
        "tags": ("left_turn", "town"),
    },
    "R5": {
        "lanes": [
            ("u31<0", "u31<1", 0),
            ("u31<1", "u30<0", 0),
            ("u30<0", "u30<1", 0),
            ("u30<1", "t02<0", 0),
            ("t02<0", "t02<1", 0),
        ],
        "start": (98.25, 393.5, -90.0),
        "goal": (48.5, 231.75),
        "tags": ("right_turn", "town", "cross_junction"),
    },
}
