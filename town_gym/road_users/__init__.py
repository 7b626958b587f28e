"""The other road users: vehicles and walkers.

The lanes they drive on (``lane_graph``), the walkers (``pedestrians``) and the traffic that
drives the vehicles and steps the walkers (``traffic``); ``docs/traffic.md`` is the manual.
"""

from town_gym import quiet_highway_env  # noqa: F401  (highway-env, the caller's os.environ kept)
