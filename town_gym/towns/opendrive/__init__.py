"""OpenDRIVE road networks (CARLA's real towns) as highway-env lanes and ``town_gym.road.town.Town`` objects.

One concept per module:

- ``parser.py``: XML -> typed frozen dataclasses (:func:`~town_gym.towns.opendrive.parser.read_opendrive`);
- ``geometry.py``: reference lines (line, arc), lane offsets and widths, sampling;
- ``lanes.py``: :class:`~town_gym.towns.opendrive.lanes.SampledLane`, a highway-env lane of varying width;
- ``network.py``: lanes of every type, links, junctions, the highway-env graph;
- ``convert.py``: the network as a ``Town`` (surfaces, markings, junction lanes, lane index);
- ``carla_towns.py``: CARLA's Town01-Town07, file look-up and the disk cache.

See ``docs/opendrive.md``. Road networks of the CARLA towns: "CARLA Simulator, Computer Vision
Center (CVC), UAB".
"""

CARLA_TOWNS: tuple[str, ...] = ("Town01", "Town02", "Town03", "Town04", "Town05", "Town06", "Town07")
"""CARLA's names of the real towns (the OpenDRIVE files ``TownNN.xodr``)."""
CARLA_TOWN_NAMES: tuple[str, ...] = tuple(f"Carla{t}" for t in CARLA_TOWNS)
"""Their town-gym names, ``"CarlaTown01"`` ... ``"CarlaTown07"`` (kept here, light to import, for the
env registration in ``town_gym/__init__.py``)."""
