"""The towns: their names, the source / held-out split, and the catalogue that builds and caches them.

- ``get_town(name)``: the :class:`~town_gym.road.town.Town` (built once per process, about 0.2-0.6 s),
  with its six validated routes in ``town.routes``.
- ``build_town(name)``: a fresh build (no cache).
- The town split, stated here only: ``TOWN_NAMES``, ``SOURCE_TOWNS`` (Town05, Town06, the
  training towns), ``HELD_OUT_TOWNS`` (Town03, Town04, evaluation only), ``DOMAIN_LABELS``
  (Town05: 0, Town06: 1), and :class:`HeldOutTownError` for a held-out town where only a source
  town may go.

The built-in towns are built by :mod:`town_gym.towns.layouts` (one module per town); their
routes live in the data files ``town_gym/routes/townNN.yaml``. The real CARLA towns
``CarlaTown01`` ... ``CarlaTown07`` (``CARLA_TOWN_NAMES``, converted from their OpenDRIVE files by
:mod:`town_gym.towns.opendrive`, routes in ``town_gym/routes/carla_townNN.yaml``) are served by the
same :func:`get_town`; ``TOWN_NAMES`` and the split name the built-in towns.

>>> from town_gym.towns import get_town
>>> town = get_town("Town05")
>>> sorted(town.routes)
['R0', 'R1', 'R2', 'R3', 'R4', 'R5']
"""

from __future__ import annotations

import importlib
from functools import cache
from typing import TYPE_CHECKING

from town_gym.towns.opendrive import CARLA_TOWN_NAMES  # names only: light to import

if TYPE_CHECKING:  # the split alone (cli, dreamer_plugin) must not load numba and highway-env
    from town_gym.road.town import Town

TOWN_NAMES: tuple[str, ...] = ("Town03", "Town04", "Town05", "Town06")
SOURCE_TOWNS: tuple[str, ...] = ("Town05", "Town06")
HELD_OUT_TOWNS: tuple[str, ...] = ("Town03", "Town04")
DOMAIN_LABELS: dict[str, int] = {"Town05": 0, "Town06": 1}


class HeldOutTownError(ValueError):
    """A held-out (or unknown) town where only a source town may go: training, selection, a town loss.

    The one class: ``cli.environment`` and ``dreamer_plugin.auxiliary`` raise and re-export it.
    """


def check_town_name(name: str) -> str:
    """Return ``name`` if it is a town (built-in or real), else raise ``ValueError`` listing them."""
    if name not in TOWN_NAMES and name not in CARLA_TOWN_NAMES:
        raise ValueError(f"unknown town {name!r}; valid towns: {', '.join(TOWN_NAMES + CARLA_TOWN_NAMES)}")
    return name


def build_town(name: str) -> Town:
    """Build a town and its validated routes from scratch (no cache); see :func:`get_town`."""
    from town_gym.routes import load_routes

    check_town_name(name)
    if name in CARLA_TOWN_NAMES:
        from town_gym.towns.opendrive.carla_towns import build_carla_town

        town = build_carla_town(name)
    else:
        town = importlib.import_module(f"town_gym.towns.layouts.{name.lower()}").build()
    town.routes.update(load_routes(town))
    return town


@cache
def _cached(name: str) -> Town:
    if name in CARLA_TOWN_NAMES:  # shared with town_gym.towns.opendrive.carla_towns.get_carla_town
        from town_gym.towns.opendrive.carla_towns import get_carla_town_with_routes

        return get_carla_town_with_routes(name)
    return build_town(name)


def get_town(name: str) -> Town:
    """The town of that name, built once per process and shared afterwards.

    Args:
        name: one of ``TOWN_NAMES`` or ``CARLA_TOWN_NAMES``.

    Raises:
        ValueError: for an unknown name (the message lists the valid ones).
    """
    return _cached(check_town_name(name))


__all__ = [
    "CARLA_TOWN_NAMES",
    "DOMAIN_LABELS",
    "HELD_OUT_TOWNS",
    "HeldOutTownError",
    "SOURCE_TOWNS",
    "TOWN_NAMES",
    "build_town",
    "check_town_name",
    "get_town",
]
