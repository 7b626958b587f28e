"""The road model every part reads.

The town's data (``town``: lanes, markings, surfaces, structures, routes), the lane index
(``lane_index``), collision geometry (``collision``) and the ego's lane status (``lane_monitor``);
see ``docs/architecture.md``.
"""

from town_gym import quiet_highway_env  # noqa: F401  (highway-env, the caller's os.environ kept)
