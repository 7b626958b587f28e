"""A data-only file format for converted towns: JSON structure plus numpy arrays, never pickle.

The disk cache of :mod:`town_gym.towns.opendrive.carla_towns` may be shared (``$TOWN_GYM_CACHE``), so
reading it must never run code: :func:`load` reads one ``.npz`` with ``allow_pickle=False``
and rebuilds objects only of the classes in :data:`CLASSES`, by setting their attributes
(``object.__new__`` and ``__dict__``; no constructor, no ``__setstate__``, no import by name).
A file that is not of this format, or names any other class, raises :class:`StoreError`.

Layout of the file (``np.savez``, uncompressed; members are read when a part needs them):

- ``format``: the format's version (:data:`FORMAT`);
- ``part_<name>``: a part's JSON, as uint8 bytes: ``[{"h": schemas}, tree]`` (parts load one at
  a time: the town first, the network only when asked for);
- ``data_<name>_<code>``: every array of that part, by dtype (``f8``, ``i8``, ``b1``, ...),
  flattened and concatenated; a JSON node ``{"a": [code, offset, shape]}`` is a view into it.

JSON nodes: scalars and strings as themselves, ``[...]`` a list, ``{"t": [...]}`` a tuple,
``{"s": [...]}`` a frozenset, ``{"S": [...]}`` a set, ``{"d": [[key, value], ...]}`` a dict (any
keys), ``{"e": [enum, value]}`` an enum member, ``{"o": [schema, id, [value, ...]]}`` an object
whose class and attribute names are the part's schema number ``schema`` (``[class, attr, ...]``),
and ``{"r": id}`` a reference to an object met before (in this part or an earlier one), so shared
objects stay shared: a network's lanes are the town's lanes. Decoding runs bottom-up in
``json.loads``' ``object_hook``, so a file cannot hold a cycle.
"""

from __future__ import annotations

from town_gym import quiet_highway_env  # noqa: F401  (before highway-env: the caller's os.environ kept)

# isort: split

import enum
import io
import json
import math
import zipfile
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
from highway_env.road.lane import CircularLane, LineType, SineLane, StraightLane
from highway_env.road.road import RoadNetwork

from town_gym.road.lane_index import LaneIndex
from town_gym.road.town import Ceiling, Marking, Structure, Surface, Town
from town_gym.towns.opendrive.lanes import SampledLane
from town_gym.towns.opendrive.network import MarkLine, NetworkLane, OpenDriveNetwork
from town_gym.towns.opendrive.parser import RoadMark

FORMAT = 1
"""Version of the layout; a file of another version is rejected (and the cache rebuilds it)."""

CLASSES: dict[str, type] = {
    c.__name__: c
    for c in (
        Town, LaneIndex, Surface, Marking, Structure, Ceiling, RoadNetwork, StraightLane, CircularLane,
        SineLane, SampledLane, OpenDriveNetwork, NetworkLane, MarkLine, RoadMark,
    )
}
"""The only classes a file may hold objects of."""
ENUMS: dict[str, type[enum.Enum]] = {"LineType": LineType}
"""The only enums a file may hold members of."""


_DECODE_ERRORS = (ValueError, TypeError, KeyError, IndexError, AttributeError, OSError, zipfile.BadZipFile)


class StoreError(ValueError):
    """A file that is not a town store of this version, or holds something it may not."""


@dataclass
class _Writer:
    arrays: dict[str, list[np.ndarray]] = field(default_factory=dict)
    sizes: dict[str, int] = field(default_factory=dict)
    ids: dict[int, int] = field(default_factory=dict)
    schemas: dict[tuple, int] = field(default_factory=dict)
    keep: list[Any] = field(default_factory=list)  # the objects behind ``ids`` stay alive while writing

    def node(self, v: Any) -> Any:
        if v is None or isinstance(v, (bool, str)):
            return v
        if isinstance(v, enum.Enum):
            name = type(v).__name__
            if ENUMS.get(name) is not type(v):
                raise StoreError(f"cannot store the enum {type(v).__qualname__}")
            return {"e": [name, v.value]}
        if isinstance(v, np.bool_):
            return bool(v)
        if isinstance(v, (int, np.integer)):
            return int(v)
        if isinstance(v, (float, np.floating)):
            return float(v)
        if isinstance(v, np.ndarray):
            return {"a": self.array(v)}
        if isinstance(v, list):
            return [self.node(x) for x in v]
        if isinstance(v, tuple):
            return {"t": [self.node(x) for x in v]}
        if isinstance(v, frozenset):
            return {"s": [self.node(x) for x in v]}
        if isinstance(v, set):
            return {"S": [self.node(x) for x in v]}
        if isinstance(v, dict):
            return {"d": [[self.node(k), self.node(x)] for k, x in v.items()]}
        name = type(v).__name__
        if CLASSES.get(name) is not type(v):
            raise StoreError(f"cannot store an object of {type(v).__module__}.{type(v).__qualname__}")
        if id(v) in self.ids:
            return {"r": self.ids[id(v)]}
        k = self.ids[id(v)] = len(self.ids)
        self.keep.append(v)
        attrs = vars(v)
        schema = self.schemas.setdefault((name, *attrs), len(self.schemas))
        return {"o": [schema, k, [self.node(x) for x in attrs.values()]]}

    def array(self, a: np.ndarray) -> list:
        if a.dtype.kind not in "biuf" or a.dtype.byteorder == ">":
            raise StoreError(f"cannot store an array of dtype {a.dtype}")
        code = a.dtype.str.lstrip("<|=")
        off = self.sizes.get(code, 0)
        self.arrays.setdefault(code, []).append(np.ascontiguousarray(a).ravel())
        self.sizes[code] = off + a.size
        return [code, off, list(a.shape)]


def write(f: IO[bytes], parts: dict[str, Any]) -> None:
    """Write ``parts`` (``{"town": town, "network": net}``, in the order they will be loaded) to ``f``.

    Raises:
        StoreError: an object of a class outside :data:`CLASSES` (or an array of object dtype).
    """
    w = _Writer()
    members = {"format": np.array(FORMAT)}
    for name, obj in parts.items():
        w.arrays, w.sizes, w.schemas = {}, {}, {}
        tree = w.node(obj)
        head = {"h": [list(k) for k in w.schemas]}  # [class, attr, ...] by schema number
        members[f"part_{name}"] = np.frombuffer(json.dumps([head, tree]).encode(), dtype=np.uint8)
        for code, chunks in w.arrays.items():
            members[f"data_{name}_{code}"] = np.concatenate(chunks)
    np.savez(f, **members)


class Store:
    """An opened file: its parts decode on demand, each once, sharing the objects already decoded.

    Raises:
        StoreError: (from :meth:`part` or the constructor) a file that is not of this format.
    """

    def __init__(self, source: str | Path | IO[bytes]) -> None:
        try:
            self._z = np.load(source, allow_pickle=False)  # members are read when first asked for
            if not isinstance(self._z, np.lib.npyio.NpzFile):
                raise ValueError("a single array, not an npz archive")
            fmt = self._z["format"] if "format" in self._z.files else None
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:  # a pickle, garbage, truncated
            why = str(e).splitlines()[0] if str(e) else type(e).__name__
            raise StoreError(f"not a town store: {why}") from e
        if fmt is None or fmt.shape != () or int(fmt) != FORMAT:
            got = None if fmt is None else fmt.tolist()
            raise StoreError(f"town store format {got!r}, expected {FORMAT}")
        self._objects: dict[int, Any] = {}
        self._done: dict[str, Any] = {}
        self._data: dict[str, np.ndarray] = {}
        self._schemas: list = []

    @property
    def parts(self) -> tuple[str, ...]:  # noqa: D102
        return tuple(k[5:] for k in self._z.files if k.startswith("part_"))

    def part(self, name: str) -> Any:
        """The object of part ``name``, decoded the first time it is asked for."""
        if name not in self._done:
            if name not in self.parts:
                raise StoreError(f"town store has no part {name!r} (parts: {', '.join(self.parts)})")
            try:
                prefix = f"data_{name}_"
                self._data = {k[len(prefix):]: self._z[k] for k in self._z.files if k.startswith(prefix)}
                text = self._z[f"part_{name}"].tobytes().decode()
                head, tree = json.loads(text, object_hook=self._hook)
                if head is not None:
                    raise StoreError("town store: a part starts with its schemas")
                self._done[name] = tree
            except StoreError:
                raise
            except _DECODE_ERRORS as e:
                raise StoreError(f"town store part {name!r} is malformed ({type(e).__name__}: {e})") from e
            finally:
                self._data = {}
            if len(self._done) == len(self.parts):
                self._z.close()
        return self._done[name]

    def _hook(self, n: dict) -> Any:
        """Decode one JSON object, its contents decoded already (``json.loads``' ``object_hook``)."""
        if len(n) != 1:
            raise StoreError(f"town store: unexpected node {str(n)[:60]}")
        tag, v = n.popitem()
        if tag == "a":
            code, off, shape = v
            size = math.prod(shape)
            buf = self._data[code]
            if not (0 <= off and off + size <= buf.size):
                raise StoreError(f"town store: array out of range ({code}, {off}, {shape})")
            return buf[off : off + size].reshape(shape)
        if tag == "t":
            return tuple(v)
        if tag == "o":
            schema, k, values = v
            name, *attrs = self._schemas[schema]
            obj = object.__new__(CLASSES[name])
            obj.__dict__.update(zip(attrs, values, strict=True))
            self._objects[k] = obj
            return obj
        if tag == "r":
            return self._objects[v]
        if tag == "d":
            return {k: x for k, x in v}
        if tag == "e":
            name, value = v
            if name not in ENUMS:
                raise StoreError(f"town store names the enum {name!r}, which it may not hold")
            return ENUMS[name](value)
        if tag == "s":
            return frozenset(v)
        if tag == "S":
            return set(v)
        if tag == "h":  # the part's schemas: [[class, attr, ...], ...], first in the part
            for name, *attrs in v:
                if name not in CLASSES or not all(isinstance(a, str) for a in attrs):
                    raise StoreError(f"town store names the class {name!r}, which it may not hold")
            self._schemas = v
            return None
        raise StoreError(f"town store: unknown node tag {tag!r}")


def dumps(parts: dict[str, Any]) -> bytes:
    """:func:`write` into bytes (tests, sizes)."""
    buf = io.BytesIO()
    write(buf, parts)
    return buf.getvalue()


def load(source: str | Path | IO[bytes], names: Iterable[str] = ()) -> Store:
    """Open a file (see :class:`Store`) and decode the parts ``names`` at once."""
    store = Store(source)
    for name in names:
        store.part(name)
    return store


__all__ = ["CLASSES", "ENUMS", "FORMAT", "Store", "StoreError", "dumps", "load", "write"]
