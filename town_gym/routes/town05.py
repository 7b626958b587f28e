"""Town05 route table.

Town05 routes: avenue through a cross junction and over the canal bridge, turns at cross
junctions, the ring highway's corner and a left turn off the ring.

Plain data, validated by :func:`town_gym.routes.load_routes`. Lanes are highway-env
(from, to, index) ids; start is (x, y, heading_deg), goal (x, y), metres.
"""

ROUTES = {
    "R0": {
        "lanes": [("r11>0", "r11>1", 1), ("r11>1", "r12>0", 1), ("r12>0", "r12>1", 1)],
        "start": (-130.0, -5.25, 0.0),
        "goal": (20.0, -5.25),
        "tags": ("straight", "cross_junction", "bridge"),
    },
    "R1": {
        "lanes": [("c11>0", "c11>1", 1), ("c11>1", "r12>0", 0), ("r12>0", "r12>1", 2)],
        "start": (-44.75, -80.0, 90.0),
        "goal": (20.0, -8.75),
        "tags": ("right_turn", "cross_junction"),
    },
    "R2": {
        "lanes": [("r22>0", "r22>1", 0), ("r22>1", "c23>0", 0), ("c23>0", "c23>1", 0)],
        "start": (-30.0, 98.25, 0.0),
        "goal": (51.75, 145.0),
        "tags": ("left_turn", "cross_junction"),
    },
    "R3": {
        "lanes": [("ringNE>0", "ringNE>1", 1), ("ringNE>1", "ringNE>2", 1), ("ringNE>2", "ringNE>3", 1)],
        "start": (220.25, 58.5, 90.0),
        "goal": (110.0, 180.25),
        "tags": ("curve", "ring_highway", "bridge"),
    },
    "R4": {
        "lanes": [
            ("ringNE>2", "ringNE>3", 0),
            ("ringNE>3", "ringNE>3~c23<0.0.1", 0),
            ("ringNE>3~c23<0.0.1", "c23<0", 0),
            ("c23<0", "c23<1", 0),
        ],
        "start": (165.0, 176.75, 180.0),
        "goal": (48.25, 131.5),
        "tags": ("left_turn", "ring_highway"),
    },
    "R5": {
        "lanes": [
            ("r03<0", "r03<1", 1),
            ("r03<1", "r02<0", 1),
            ("r02<0", "r02<1", 1),
            ("r02<1", "c11>0", 0),
            ("c11>0", "c11>1", 1),
        ],
        "start": (127.0, -94.75, 180.0),
        "goal": (-44.75, -65.0),
        "tags": ("straight", "right_turn", "cross_junction", "bridge"),
    },
}
