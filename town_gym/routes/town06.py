"""Town06 route table.

Town06 routes: a highway straight, entrance and exit ramps (with the turns onto and off them),
the Michigan left through the median crossover, and a right-turn lane.

Plain data, validated by :func:`town_gym.routes.load_routes`. Lanes are highway-env
(from, to, index) ids; start is (x, y, heading_deg), goal (x, y), metres.
"""

ROUTES = {
    "R0": {
        "lanes": [("hs0>0", "hs0>1", 2)],
        "start": (-450.0, -250.75, 0.0),
        "goal": (-250.0, -250.75),
        "tags": ("straight", "highway"),
    },
    "R1": {
        "lanes": [
            ("cn0>0", "cn0>1", 0),
            ("cn0>1", "cn0>1~rnin>0.0.1", 0),
            ("cn0>1~rnin>0.0.1", "rnin>0", 0),
            ("rnin>0", "rnin>1", 0),
            ("rnin>1", "hn0>1", 0),
            ("hn0>1", "hn1>1", 4),
        ],
        "start": (-205.0, 148.25, 0.0),
        "goal": (-30.0, 222.25),
        "tags": ("left_turn", "ramp", "entrance_ramp", "curve"),
    },
    "R2": {
        "lanes": [
            ("hn0>1", "hn1>1", 4),
            ("hn1>1", "rnout>1", 0),
            ("rnout>1", "rnout>2", 0),
            ("rnout>2", "cn2<0", 0),
            ("cn2<0", "cn2<1", 1),
        ],
        "start": (20.0, 222.25, 0.0),
        "goal": (60.0, 155.25),
        "tags": ("ramp", "exit_ramp", "curve", "right_turn"),
    },
    "R3": {
        "lanes": [
            ("bl1>0", "bl1>1", 0),
            ("bl1>1", "bl2>0", 0),
            ("bl2>0", "bl2>1", 0),
            ("bl2>1", "bl2>1~bl2<0.0.1", 0),
            ("bl2>1~bl2<0.0.1", "bl2<0", 0),
            ("bl2<0", "bl2<1", 2),
            ("bl2<1", "s1>0", 0),
            ("s1>0", "s1>1", 1),
        ],
        "start": (-45.0, -8.75, 0.0),
        "goal": (5.25, 63.5),
        "tags": ("michigan_left", "u_turn", "right_turn", "turn_lane"),
    },
    "R4": {
        "lanes": [
            ("bl1>0", "bl1>1", 2),
            ("bl1>1", "s0<0", 0),
            ("s0<0", "s0<1", 1),
            ("s0<1", "cs1<0", 0),
            ("cs1<0", "cs1<1", 1),
        ],
        "start": (-46.0, -15.75, 0.0),
        "goal": (-60.0, -144.75),
        "tags": ("turn_lane", "right_turn"),
    },
    "R5": {
        "lanes": [
            ("cs2>0", "cs2>1", 1),
            ("cs2>1", "rsin>0", 0),
            ("rsin>0", "rsin>1", 0),
            ("rsin>1", "hs1<0", 0),
            ("hs1<0", "hs0<0", 5),
        ],
        "start": (40.0, -155.25, 0.0),
        "goal": (-0.25, -218.75),
        "tags": ("right_turn", "ramp", "entrance_ramp", "curve"),
    },
}
