"""Town raster: the flat ground of a town painted once into a palette-indexed mip pyramid.

Level 0 holds one class index per texel (``uint8``; see :data:`GROUND_CLASSES`): surfaces in
the town's list order, then markings, then the footprints of vertical structures (for the bird's
eye view). Bit ``0x80`` (:data:`SHADE_BIT`) marks ground under a ceiling (tunnel roof, overpass
deck), which the renderer darkens. Level ``k >= 1`` covers ``2**k x 2**k`` level-0 texels with
three bytes: the two most frequent classes of the block and the share of the first among the two
(0..255), so a colour is ``w * palette[c1] + (1 - w) * palette[c2]`` whatever the palette is:
thin markings fade smoothly with distance instead of shimmering, and the style can change at run
time without rebuilding the raster.

The raster is cached on disk (``$TOWN_GYM_CACHE`` or ``~/.cache/town_gym``), keyed by a hash of
the town's geometry and the raster parameters; it is written to a temporary file and renamed,
and loaded with ``np.load(mmap_mode="r")`` so that processes share its pages. Building a new
raster keeps only the three newest of that town's cached files.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numba
import numpy as np

from town_gym.atomic_write import atomic_write

RASTER_VERSION = 3
CACHE_KEEP_PER_TOWN = 3  # cached rasters kept per town name (other parameters or older geometry)

_SURFACES = (
    "road",
    "sidewalk",
    "curb",
    "grass",
    "plaza",
    "median",
    "shoulder",
    "parking",
    "water",
    "bridge",
    "other_surface",
)
_MARKINGS = (
    "broken_white",
    "solid_white",
    "double_yellow",
    "solid_yellow",
    "broken_yellow",
    "stop_line",
    "crosswalk",
)
_STRUCTURES = ("building", "barrier", "tunnel_wall", "pole", "pillar", "wall", "other_structure")
GROUND_CLASSES: tuple[str, ...] = ("offroad",) + _SURFACES + _MARKINGS + _STRUCTURES
"""Ground classes of the raster, in index order (0 ``offroad``: terrain outside every surface).
Surface kinds not listed map to ``other_surface``, structure kinds to ``other_structure``."""
CLASS_INDEX = {name: i for i, name in enumerate(GROUND_CLASSES)}
SURFACE_CLASSES = frozenset(_SURFACES)
MARKING_CLASSES = frozenset(_MARKINGS)
STRUCTURE_CLASSES = frozenset(_STRUCTURES)
SHADE_BIT = 0x80
N_BINS = 64  # histogram bins: 32 classes x shaded/unshaded


@dataclass(frozen=True)
class RasterParams:
    """Parameters of a town raster.

    Attributes:
        resolution: level-0 texel size, m.
        margin: extra ground around the town bounds, m.
        dash_length: painted length of a broken marking, m.
        gap_length: gap between dashes of a broken marking, m.
        min_texel: the coarsest mip level has texels of at least this size, m.
    """

    resolution: float = 0.1
    margin: float = 40.0
    dash_length: float = 3.0
    gap_length: float = 6.0
    min_texel: float = 12.8


@dataclass(frozen=True)
class TownRaster:
    """A loaded (memory-mapped) town raster.

    Attributes:
        data: flat ``uint8`` array: level 0 (``height * width`` class indices), then each mip
            level's ``(h, w, 3)`` bytes.
        x0: world x of the left edge of texel column 0, m.
        y0: world y of the bottom edge of texel row 0, m (rows grow northwards).
        resolution: level-0 texel size, m.
        widths: ``(L,)`` texel columns per level.
        heights: ``(L,)`` texel rows per level.
        offsets: ``(L,)`` start of each level in ``data``.
        key: cache key (hash) of the geometry and parameters.
        path: file it was loaded from (None if built in memory only).
    """

    data: np.ndarray
    x0: float
    y0: float
    resolution: float
    widths: np.ndarray
    heights: np.ndarray
    offsets: np.ndarray
    key: str
    path: Path | None

    @property
    def levels(self) -> int:
        """Number of mip levels, level 0 included."""
        return len(self.widths)

    def level0(self) -> np.ndarray:
        """Level 0 as a ``(height, width)`` array of class indices (row 0 is the southern edge)."""
        h, w = int(self.heights[0]), int(self.widths[0])
        return self.data[: h * w].reshape(h, w)

    def classes_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Level-0 class index (shade bit cleared) at world points, ``offroad`` outside the raster."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        j = np.floor((x - self.x0) / self.resolution).astype(np.int64)
        i = np.floor((y - self.y0) / self.resolution).astype(np.int64)
        h, w = int(self.heights[0]), int(self.widths[0])
        inside = (i >= 0) & (i < h) & (j >= 0) & (j < w)
        out = np.zeros(x.shape, dtype=np.uint8)
        out[inside] = self.level0()[i[inside], j[inside]] & (SHADE_BIT - 1)
        return out


def cache_dir() -> Path:
    """Folder of cached rasters: ``$TOWN_GYM_CACHE`` if set, else ``~/.cache/town_gym``, plus ``/raster``."""
    root = os.environ.get("TOWN_GYM_CACHE")
    base = Path(root) if root else Path.home() / ".cache" / "town_gym"
    return base / "raster"


_TWO_LINES = {
    "double_yellow": ("double_yellow", "double_yellow"),
    "solid_broken_yellow": ("solid_yellow", "broken_yellow"),
    "broken_solid_yellow": ("broken_yellow", "solid_yellow"),
}
"""The raster classes of a two-line marking's left and right lines (``town.TWO_LINE_MARKINGS``)."""


def _class_of(kind: str, default: str) -> int:
    return CLASS_INDEX.get(kind, CLASS_INDEX[default])


def geometry_key(town: Any, params: RasterParams) -> str:
    """Hash of everything the raster depends on: the town's ground geometry and ``params``."""
    h = hashlib.sha256()
    h.update(f"v{RASTER_VERSION}|{params}|{town.name}|{tuple(float(b) for b in town.bounds)}".encode())
    for group, items in (
        ("S", town.surfaces),
        ("M", town.markings),
        ("T", town.structures),
        ("C", town.ceilings),
    ):
        h.update(group.encode())
        for it in items:
            pts = it.polygon if hasattr(it, "polygon") else it.points
            h.update(str(getattr(it, "kind", "")).encode())
            h.update(repr(float(getattr(it, "width", 0.0))).encode())
            h.update(np.ascontiguousarray(pts, dtype=np.float64).tobytes())
    return h.hexdigest()[:24]


# --------------------------------------------------------------------------------------------
# Painting kernels


@numba.njit(cache=True)
def _fill_polygon(img, x0, y0, res, poly, value, shade):  # pragma: no cover - compiled
    h, w = img.shape
    n = poly.shape[0]
    ymin = poly[:, 1].min()
    ymax = poly[:, 1].max()
    i0 = max(int(math.floor((ymin - y0) / res - 0.5)), 0)
    i1 = min(int(math.ceil((ymax - y0) / res - 0.5)), h - 1)
    xs = np.empty(n, dtype=np.float64)
    for i in range(i0, i1 + 1):
        yc = y0 + (i + 0.5) * res
        k = 0
        for e in range(n):
            ax, ay = poly[e, 0], poly[e, 1]
            bx, by = poly[(e + 1) % n, 0], poly[(e + 1) % n, 1]
            if (ay <= yc < by) or (by <= yc < ay):
                xs[k] = ax + (yc - ay) * (bx - ax) / (by - ay)
                k += 1
        if k < 2:
            continue
        xk = np.sort(xs[:k])
        for p in range(0, k - 1, 2):
            j0 = max(int(math.ceil((xk[p] - x0) / res - 0.5)), 0)
            j1 = min(int(math.floor((xk[p + 1] - x0) / res - 0.5)), w - 1)
            for j in range(j0, j1 + 1):
                if shade:
                    img[i, j] = img[i, j] | 0x80
                else:
                    img[i, j] = value | (img[i, j] & 0x80)


@numba.njit(cache=True)
def _draw_polyline(img, x0, y0, res, pts, half_width, value, dash_on, dash_off):  # pragma: no cover
    h, w = img.shape
    s_acc = 0.0
    period = dash_on + dash_off
    for k in range(pts.shape[0] - 1):
        ax, ay = pts[k, 0], pts[k, 1]
        bx, by = pts[k + 1, 0], pts[k + 1, 1]
        dx, dy = bx - ax, by - ay
        seg = math.sqrt(dx * dx + dy * dy)
        if seg < 1e-9:
            continue
        j0 = max(int(math.floor((min(ax, bx) - half_width - x0) / res)), 0)
        j1 = min(int(math.ceil((max(ax, bx) + half_width - x0) / res)), w - 1)
        i0 = max(int(math.floor((min(ay, by) - half_width - y0) / res)), 0)
        i1 = min(int(math.ceil((max(ay, by) + half_width - y0) / res)), h - 1)
        for i in range(i0, i1 + 1):
            yc = y0 + (i + 0.5) * res
            for j in range(j0, j1 + 1):
                xc = x0 + (j + 0.5) * res
                t = ((xc - ax) * dx + (yc - ay) * dy) / (seg * seg)
                if t < 0.0 or t > 1.0:
                    # round joins only inside a dash: extend a little past the ends
                    if t < -half_width / seg or t > 1.0 + half_width / seg:
                        continue
                    t = min(max(t, 0.0), 1.0)
                px, py = ax + t * dx - xc, ay + t * dy - yc
                if px * px + py * py > half_width * half_width:
                    continue
                if dash_off > 0.0:
                    s = s_acc + t * seg
                    if (s % period) >= dash_on:
                        continue
                img[i, j] = value | (img[i, j] & 0x80)
        s_acc += seg


@numba.njit(cache=True)
def _build_mip(level0, out, block):  # pragma: no cover - compiled
    h0, w0 = level0.shape
    hl, wl = out.shape[0], out.shape[1]
    hist = np.zeros(N_BINS, dtype=np.int32)
    for bi in range(hl):
        for bj in range(wl):
            i_end = min((bi + 1) * block, h0)
            j_end = min((bj + 1) * block, w0)
            for i in range(bi * block, i_end):
                for j in range(bj * block, j_end):
                    v = level0[i, j]
                    hist[(v & 31) | ((v >> 7) << 5)] += 1
            best1, best2 = -1, -1
            n1, n2 = 0, 0
            for i in range(bi * block, i_end):
                for j in range(bj * block, j_end):
                    v = level0[i, j]
                    b = (v & 31) | ((v >> 7) << 5)
                    c = hist[b]
                    if b == best1 or b == best2:
                        continue
                    if c > n1:
                        best2, n2 = best1, n1
                        best1, n1 = b, c
                    elif c > n2:
                        best2, n2 = b, c
            for i in range(bi * block, i_end):
                for j in range(bj * block, j_end):
                    v = level0[i, j]
                    hist[(v & 31) | ((v >> 7) << 5)] = 0
            if best2 < 0:
                best2, n2 = best1, 0
            out[bi, bj, 0] = (best1 & 31) | ((best1 >> 5) << 7)
            out[bi, bj, 1] = (best2 & 31) | ((best2 >> 5) << 7)
            out[bi, bj, 2] = int(255.0 * n1 / (n1 + n2) + 0.5)


def _offset_polyline(points: np.ndarray, offset: float) -> np.ndarray:
    """Offset a polyline to the left by ``offset`` metres (mitred at the vertices)."""
    p = np.asarray(points, dtype=np.float64)
    d = np.diff(p, axis=0)
    n = np.linalg.norm(d, axis=1, keepdims=True)
    n[n < 1e-12] = 1.0
    t = d / n
    normals = np.column_stack([-t[:, 1], t[:, 0]])
    vn = np.empty_like(p)
    vn[0] = normals[0]
    vn[-1] = normals[-1]
    if len(p) > 2:
        m = normals[:-1] + normals[1:]
        m /= np.maximum(np.linalg.norm(m, axis=1, keepdims=True), 1e-12)
        cosang = np.maximum(np.sum(m * normals[1:], axis=1, keepdims=True), 0.3)
        vn[1:-1] = m / cosang
    return p + offset * vn


def paint_level0(town: Any, params: RasterParams) -> tuple[np.ndarray, float, float]:
    """Paint level 0 of a town raster.

    Returns:
        ``(level0, x0, y0)``: the ``(H, W)`` class array and the world position of its corner.
    """
    xmin, ymin, xmax, ymax = (float(b) for b in town.bounds)
    res = params.resolution
    x0, y0 = xmin - params.margin, ymin - params.margin
    w = int(math.ceil((xmax - xmin + 2 * params.margin) / res))
    h = int(math.ceil((ymax - ymin + 2 * params.margin) / res))
    img = np.zeros((h, w), dtype=np.uint8)
    for s in town.surfaces:
        _fill_polygon(
            img,
            x0,
            y0,
            res,
            np.ascontiguousarray(s.polygon, dtype=np.float64),
            _class_of(s.kind, "other_surface"),
            False,
        )
    # a line thinner than 1.2 texels would break into dashes where it runs diagonally
    min_half = 0.6 * res
    for m in town.markings:
        pts = np.ascontiguousarray(m.points, dtype=np.float64)
        if len(pts) < 2:
            continue
        width = float(m.width)
        if m.kind in _TWO_LINES:
            line = width / 3.0
            for off, kind in zip((line, -line), _TWO_LINES[m.kind], strict=True):  # left, then right
                on, gap = (params.dash_length, params.gap_length) if kind.startswith("broken") else (1.0, 0.0)
                _draw_polyline(
                    img,
                    x0,
                    y0,
                    res,
                    np.ascontiguousarray(_offset_polyline(pts, off)),
                    max(line / 2.0, min_half),
                    CLASS_INDEX[kind],
                    on,
                    gap,
                )
        else:
            broken = m.kind.startswith("broken")
            on, off = (params.dash_length, params.gap_length) if broken else (1.0, 0.0)
            _draw_polyline(
                img, x0, y0, res, pts, max(width / 2.0, min_half), _class_of(m.kind, "solid_white"), on, off
            )
    for st in town.structures:
        _fill_polygon(
            img,
            x0,
            y0,
            res,
            np.ascontiguousarray(st.polygon, dtype=np.float64),
            _class_of(st.kind, "other_structure"),
            False,
        )
    for c in town.ceilings:
        _fill_polygon(img, x0, y0, res, np.ascontiguousarray(c.polygon, dtype=np.float64), 0, True)
    return img, x0, y0


def build_raster_data(town: Any, params: RasterParams) -> tuple[np.ndarray, dict]:
    """Paint a town and build its mip pyramid.

    Returns:
        ``(data, meta)``: the flat ``uint8`` array and its description (JSON-serialisable).
    """
    level0, x0, y0 = paint_level0(town, params)
    h0, w0 = level0.shape
    widths, heights, chunks = [w0], [h0], [level0.ravel()]
    block = 2
    while params.resolution * block <= params.min_texel * 1.0001 and (block <= max(h0, w0)):
        hl, wl = -(-h0 // block), -(-w0 // block)
        out = np.empty((hl, wl, 3), dtype=np.uint8)
        _build_mip(level0, out, block)
        widths.append(wl)
        heights.append(hl)
        chunks.append(out.ravel())
        block *= 2
    offsets = np.cumsum([0] + [len(c) for c in chunks[:-1]]).tolist()
    data = np.concatenate(chunks)
    meta = {
        "version": RASTER_VERSION,
        "x0": x0,
        "y0": y0,
        "resolution": params.resolution,
        "widths": widths,
        "heights": heights,
        "offsets": offsets,
        "town": town.name,
    }
    return data, meta


def _from_parts(data: np.ndarray, meta: dict, key: str, path: Path | None) -> TownRaster:
    return TownRaster(
        data=data,
        x0=float(meta["x0"]),
        y0=float(meta["y0"]),
        resolution=float(meta["resolution"]),
        widths=np.asarray(meta["widths"], dtype=np.int64),
        heights=np.asarray(meta["heights"], dtype=np.int64),
        offsets=np.asarray(meta["offsets"], dtype=np.int64),
        key=key,
        path=path,
    )


def load_or_build_raster(
    town: Any, params: RasterParams | None = None, cache: bool = True, directory: Path | None = None
) -> TownRaster:
    """Return a town's raster, from the disk cache when present, else built (and cached).

    Args:
        town: a :class:`town_gym.road.town.Town` (or any object with ``name, bounds, surfaces,
            markings, structures, ceilings``).
        params: raster parameters (default :class:`RasterParams`).
        cache: read and write the disk cache; False builds in memory.
        directory: cache folder (default :func:`cache_dir`).

    Returns:
        The raster; from the cache it is a read-only memory map shared between processes.
    """
    params = params or RasterParams()
    key = geometry_key(town, params)
    if not cache:
        data, meta = build_raster_data(town, params)
        return _from_parts(data, meta, key, None)
    folder = Path(directory) if directory is not None else cache_dir()
    stem = f"{town.name}-{key}"
    npy, js = folder / f"{stem}.npy", folder / f"{stem}.json"
    if npy.exists() and js.exists():
        try:
            meta = json.loads(js.read_text())
            data = np.load(npy, mmap_mode="r")
            if meta.get("version") == RASTER_VERSION and data.dtype == np.uint8:
                return _from_parts(np.asarray(data), meta, key, npy)
        except (OSError, ValueError):
            pass  # a damaged cache entry is rebuilt below
    data, meta = build_raster_data(town, params)
    folder.mkdir(parents=True, exist_ok=True)
    meta["built_at"] = time.time()
    for target, writer in (
        (npy, lambda f: np.save(f, data)),
        (js, lambda f: f.write(json.dumps(meta).encode())),
    ):
        atomic_write(target, writer)
    _prune(folder, town.name, keep=CACHE_KEEP_PER_TOWN)
    return _from_parts(np.asarray(np.load(npy, mmap_mode="r")), meta, key, npy)


def _prune(folder: Path, town_name: str, keep: int) -> None:
    """Delete all but the ``keep`` newest cached rasters of a town (a mapped file stays valid)."""
    entries = sorted(folder.glob(f"{town_name}-*.npy"), key=lambda p: p.stat().st_mtime, reverse=True)
    for old in entries[keep:]:
        for path in (old, old.with_suffix(".json")):
            try:
                path.unlink()
            except OSError:
                pass  # another process pruned it first
