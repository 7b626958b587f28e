"""One car.

Its dynamics (``dynamics``: the friction-limited single-track model), the action table
(``actions``), the car-following law shared with the traffic (``behavior``) and the privileged
route follower (``follower``); see ``docs/architecture.md``.
"""

from town_gym import quiet_highway_env  # noqa: F401  (highway-env, the caller's os.environ kept)
