"""The other road users: vehicles and walkers.

The lanes they drive on (``lane_graph``), the walkers (``pedestrians``) and the traffic that
drives the vehicles and steps the walkers (``traffic``); ``docs/traffic.md`` is the manual.
"""
