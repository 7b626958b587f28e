"""The four hand-built town layouts.

Each ``townNN.py`` module builds its town (its docstring describes the layout) with
:class:`~town_gym.towns.layouts.builder.TownBuilder`: roads in ``roads.py``, junctions and roundabouts
in ``junctions.py``, the shared geometry (lane sizes, arcs, pieces, polygons) in ``geometry.py``.
The catalogue that names and caches them is :mod:`town_gym.towns`.
"""

from town_gym import quiet_highway_env  # noqa: F401  (highway-env, the caller's os.environ kept)
