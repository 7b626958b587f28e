"""CARLA's real towns (Town01-Town07) from their OpenDRIVE files, with a disk cache.

The road networks are CARLA's, credit "CARLA Simulator, Computer Vision Center (CVC), UAB"
(:data:`ATTRIBUTION`) wherever they or data derived from them are shipped. The OpenDRIVE files
are looked up, in this order, in

1. the folder named by ``$TOWN_GYM_OPENDRIVE_DIR``;
2. a CARLA install named by ``$CARLA_ROOT`` (``CarlaUE4/Content/Carla/Maps/OpenDrive``);
3. the copies shipped in the package (``town_gym/towns/opendrive/data``, 572 KB of ``.xodr.gz`` with
   CARLA's MIT ``LICENSE``), so a fresh install needs nothing else;

as ``TownNN.xodr`` or gzip-compressed ``TownNN.xodr.gz``.

Conversion (parse + lanes + town, 5-15 s per town with its generated scenery) is cached on disk
like the camera rasters (``$TOWN_GYM_CACHE`` or ``~/.cache/town_gym``, sub-folder ``opendrive``),
keyed by a hash of the file, :data:`CONVERTER_VERSION`, the highway-env version and the
converter's source. An entry is data only (:mod:`town_gym.towns.opendrive.store`: JSON and numpy arrays,
read with ``allow_pickle=False``), so a shared cache folder cannot make a process run code; an
entry that does not read (damaged, stale, foreign) is rebuilt. The build takes a lock file
(``<name>.lock``), so processes that start together (a ``SubprocVecEnv``'s workers) convert a
town once: the others wait and then load the entry, which is written to a temporary file and
renamed. A process loads the town at once and the network only when :func:`get_carla_network`
asks for it.

>>> town = get_carla_town("Town03")        # doctest: +SKIP
>>> town.name, len(town.lane_ids)           # doctest: +SKIP
('CarlaTown03', 927)
"""

from __future__ import annotations

from town_gym import quiet_highway_env  # noqa: F401  (before highway-env: the caller's os.environ kept)

# isort: split

import fcntl
import hashlib
import logging
import os
from contextlib import contextmanager
from functools import cache
from pathlib import Path

import highway_env

from town_gym import angles
from town_gym.atomic_write import atomic_write
from town_gym.road import lane_index
from town_gym.road import town as town_module
from town_gym.road.town import Town
from town_gym.towns.layouts import builder, geometry
from town_gym.towns.opendrive import CARLA_TOWN_NAMES, CARLA_TOWNS, store
from town_gym.towns.opendrive.convert import build_opendrive_town
from town_gym.towns.opendrive.network import OpenDriveNetwork, build_network
from town_gym.towns.opendrive.parser import parse_opendrive, read_xodr
from town_gym.towns.opendrive.scenery import STYLES, SceneryStyle
from town_gym.towns.opendrive.store import Store, StoreError

_log = logging.getLogger(__name__)
CONVERTER_VERSION = 3  # bump whenever the converted network or town would change
ATTRIBUTION = "CARLA Simulator, Computer Vision Center (CVC), UAB"
CARLA_DOMAIN_LABELS: dict[str, int] = {"Town05": 0, "Town06": 1}  # the paper's source towns
PACKAGE_DATA = Path(__file__).resolve().parent / "data"
"""The OpenDRIVE files shipped with the package (CARLA's, MIT, ``LICENSE`` beside them)."""


def town_name(carla_name: str) -> str:
    """The town-gym name of a CARLA town: ``"Town03"`` -> ``"CarlaTown03"``."""
    return f"Carla{carla_name}"


def carla_name(name: str) -> str:
    """The CARLA name of a real town: ``"CarlaTown03"`` -> ``"Town03"``.

    Raises:
        ValueError: for a name not in :data:`CARLA_TOWN_NAMES`.
    """
    if name not in CARLA_TOWN_NAMES:
        raise ValueError(f"unknown real town {name!r}; valid: {', '.join(CARLA_TOWN_NAMES)}")
    return name.removeprefix("Carla")


def opendrive_dirs() -> list[Path]:
    """Folders searched for the OpenDRIVE files, in order (see the module docstring)."""
    dirs = []
    if os.environ.get("TOWN_GYM_OPENDRIVE_DIR"):
        dirs.append(Path(os.environ["TOWN_GYM_OPENDRIVE_DIR"]))
    if os.environ.get("CARLA_ROOT"):
        dirs.append(Path(os.environ["CARLA_ROOT"]) / "CarlaUE4" / "Content" / "Carla" / "Maps" / "OpenDrive")
    dirs.append(PACKAGE_DATA)
    return dirs


def find_opendrive(carla_name: str) -> Path:
    """The OpenDRIVE file of a CARLA town.

    Raises:
        ValueError: an unknown town name, or no file found (the message lists where it looked).
    """
    if carla_name not in CARLA_TOWNS:
        raise ValueError(f"unknown CARLA town {carla_name!r}; valid: {', '.join(CARLA_TOWNS)}")
    tried = []
    for d in opendrive_dirs():
        for fname in (f"{carla_name}.xodr", f"{carla_name}.xodr.gz"):
            p = d / fname
            tried.append(str(p))
            if p.is_file():
                return p
    raise ValueError(
        f"no OpenDRIVE file for {carla_name}; looked for {', '.join(tried)}. Set TOWN_GYM_OPENDRIVE_DIR "
        f"to a folder holding {carla_name}.xodr (CARLA ships it in CarlaUE4/Content/Carla/Maps/OpenDrive)"
    )


def cache_dir() -> Path:
    """Folder of cached conversions: ``$TOWN_GYM_CACHE`` (or ``~/.cache/town_gym``) plus ``/opendrive``."""
    root = os.environ.get("TOWN_GYM_CACHE")
    base = Path(root) if root else Path.home() / ".cache" / "town_gym"
    return base / "opendrive"


def cache_key(raw: bytes, name: str) -> str:
    """Cache key of a conversion: a hash of the file and of everything the conversion depends on.

    That is the file's bytes, the town name, :data:`CONVERTER_VERSION`, highway-env's version and
    the converter's source (this package, the town model ``town.py`` and ``lane_index.py``,
    ``angles.py`` and the layouts' shared ``builder.py`` and ``geometry.py``, found through their
    modules): a code change never loads a stale conversion.
    """
    h = hashlib.sha256(raw)
    h.update(f"|{name}|v{CONVERTER_VERSION}|hwenv{highway_env.__version__}".encode())
    here = Path(__file__).resolve().parent
    shared = [Path(m.__file__) for m in (town_module, lane_index, angles, builder, geometry)]
    for src in sorted(here.glob("*.py")) + shared:
        h.update(src.read_bytes())
    return h.hexdigest()[:24]


class CachedTown:
    """A converted town: the :class:`Town` at once, its network on first use (from the cache entry)."""

    def __init__(self, town: Town, network: OpenDriveNetwork | None = None, store: Store | None = None):
        self.town = town
        self._network = network
        self._store = store

    @property
    def network(self) -> OpenDriveNetwork:  # noqa: D102
        if self._network is None:
            self._network = self._store.part("network")
            self._store = None
        return self._network


def load_opendrive_town(
    path: str | Path,
    name: str,
    domain_label: int | None = None,
    cache: bool = True,
    directory: Path | None = None,
    style: SceneryStyle | None = None,
) -> tuple[OpenDriveNetwork, Town]:
    """Parse and convert an OpenDRIVE file (or load the conversion from the disk cache).

    Args:
        path: the ``.xodr`` / ``.xodr.gz`` file.
        name: the town's name.
        domain_label: the town's domain label (see :class:`town_gym.road.town.Town`).
        cache: read and write the disk cache.
        directory: cache folder (default :func:`cache_dir`).
        style: generated scenery (:data:`~town_gym.towns.opendrive.scenery.STYLES`); None: none. The
            cache entry is named by the town, so one name should always get the same style.

    Returns:
        ``(network, town)``.

    Raises:
        OpenDriveError: bad or unsupported input (one line naming the file and road).
    """
    got = open_opendrive_town(path, name, domain_label, cache, directory, style)
    return got.network, got.town


def cache_entry(path: str | Path, name: str, directory: Path | None = None) -> Path:
    """The cache file of a town's conversion (it may not exist yet)."""
    _, raw = read_xodr(Path(path))
    folder = Path(directory) if directory is not None else cache_dir()
    return folder / f"{name}-{cache_key(raw, name)}.npz"


def open_opendrive_town(
    path: str | Path,
    name: str,
    domain_label: int | None = None,
    cache: bool = True,
    directory: Path | None = None,
    style: SceneryStyle | None = None,
) -> CachedTown:
    """:func:`load_opendrive_town`, with the network decoded only when it is first read."""
    path = Path(path)
    text, raw = read_xodr(path)
    folder = Path(directory) if directory is not None else cache_dir()
    target = folder / f"{name}-{cache_key(raw, name)}.npz"
    if not cache:
        return _convert(text, path, name, domain_label, style)
    got = _read_entry(target, name, domain_label)
    if got is not None:
        return got
    folder.mkdir(parents=True, exist_ok=True)
    with _lock(folder / f"{name}.lock"):
        got = _read_entry(target, name, domain_label)  # built by another process while we waited
        if got is not None:
            return got
        _log.info("%s: converting %s into the cache (%s)", name, path.name, target)
        got = _convert(text, path, name, domain_label, style)
        atomic_write(target, lambda f: store.write(f, {"town": got.town, "network": got.network}))
        for old in [*folder.glob(f"{name}-*.npz"), *folder.glob(f"{name}-*.pkl")]:
            if old != target:
                old.unlink(missing_ok=True)  # an older conversion (a .pkl: the old format)
    return got


def _convert(text: str, path: Path, name: str, domain_label: int | None, style) -> CachedTown:
    net = build_network(parse_opendrive(text, source=path.name))
    town = build_opendrive_town(
        net,
        name,
        domain_label,
        description=f"{name}: road network of {ATTRIBUTION} (OpenDRIVE {path.name})",
        style=style,
    )
    return CachedTown(town, network=net)


def _read_entry(target: Path, name: str, domain_label: int | None) -> CachedTown | None:
    """The cached conversion, or None when there is none or it does not read as one (rebuilt then)."""
    if not target.is_file():
        return None
    try:
        st = Store(target)
        town = st.part("town")
        if isinstance(town, Town) and town.name == name and town.domain_label == domain_label:
            return CachedTown(town, store=st)
        _log.warning("%s: cache entry %s holds another town; rebuilding it", name, target)
    except (OSError, StoreError) as e:
        _log.warning("%s: cache entry %s does not read (%s); rebuilding it", name, target, e)
    return None


@contextmanager
def _lock(path: Path):
    """An exclusive ``flock`` on ``path`` (created if missing; never deleted: others may wait on it)."""
    with open(path, "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def build_carla_town(name: str) -> Town:
    """A fresh :class:`~town_gym.road.town.Town` of the real town ``name`` (``"CarlaTown03"``), no routes.

    Read from the disk cache when it holds the conversion, else converted (and cached).
    """
    return _load(carla_name(name)).town


def _load(carla: str) -> CachedTown:
    return open_opendrive_town(
        find_opendrive(carla), town_name(carla), CARLA_DOMAIN_LABELS.get(carla), style=STYLES[carla]
    )


@cache
def _cached(carla: str) -> CachedTown:
    return _load(carla)


def get_carla_network(carla_name: str) -> OpenDriveNetwork:
    """The converted network of a CARLA town (``"Town03"``), built or loaded once per process.

    Its graph lanes are the lanes of :func:`get_carla_town`'s town (the same objects).
    """
    return _cached(carla_name).network


def get_carla_town(carla_name: str) -> Town:
    """The :class:`~town_gym.road.town.Town` of a CARLA town (``"Town03"``), built or loaded once per process.

    Raises:
        ValueError: an unknown name or a missing file (see :func:`find_opendrive`).
    """
    return _cached(carla_name).town


def get_carla_town_with_routes(name: str) -> Town:
    """The real town ``name`` (``"CarlaTown03"``) with its routes R0-R5 loaded, once per process.

    The same object as :func:`get_carla_town` returns; its routes come from
    ``town_gym/routes/carla_townNN.yaml`` (validated by :func:`town_gym.routes.load_routes`).
    """
    from town_gym.routes import load_routes

    town = get_carla_town(carla_name(name))
    if not town.routes:
        town.routes.update(load_routes(town))
    return town
