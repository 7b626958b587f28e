"""One car.

Its dynamics (``dynamics``: the friction-limited single-track model), the action table
(``actions``), the car-following law shared with the traffic (``behavior``) and the privileged
route follower (``follower``); see ``docs/architecture.md``.
"""
