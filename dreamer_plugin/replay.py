"""Uniform sequence replay with episode-start flags and registrable per-step fields.

Each vectorised env writes its own ring buffer, so the steps of one buffer are consecutive in
time from its oldest to its newest entry. A sampled chunk is a window of consecutive steps of one
buffer; steps where an episode begins carry ``is_first`` (written by the learner), and the first
step of every chunk gets ``is_first`` too, so the model never carries state across a boundary it
does not see. Any field (observations, actions, extras such as embeddings or labels) is stored
the same way, so adding a field never touches the sampler.

Persistence comes in two forms. :meth:`Replay.save` writes one compressed ``.npz`` archive (SB3's
``save_replay_buffer`` shape: simple, but every call rewrites the whole buffer).
:meth:`Replay.save_chunks` is incremental, for periodic checkpoints of a large buffer: each env's
steps are cut at multiples of ``chunk`` steps into append-only, compressed chunk files, and a small
JSON manifest lists the chunks that make up the buffer. A save writes only the chunks that are not
on disk yet (the steps added since the last save, plus the newest, still partial chunk again),
then replaces the manifest. Every file is written to a temporary name and renamed, so a crash at
any moment leaves the previous manifest and every chunk it lists intact.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Iterable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from town_gym.atomic_write import atomic_write

from .world_model import FieldSpec

__all__ = ["Replay", "atomic_write", "prune_chunks", "CHUNK_STEPS"]

#: Steps per env in one chunk file of :meth:`Replay.save_chunks` (a save rewrites at most this many
#: steps per env that it wrote before: the newest, partial chunk).
CHUNK_STEPS = 1000
_MANIFEST_FORMAT = 1
_CHUNK_NAME = re.compile(r"^env(\d+)_(\d+)_(\d+)\.npz$")


def chunk_dir(manifest: str | os.PathLike) -> Path:
    """The folder of the chunk files of a :meth:`Replay.save_chunks` manifest (``replay/`` beside it).

    The writer knows no run directory: the CLI hands it ``checkpoints/step_<N>.replay.json``, so
    the chunks land in ``checkpoints/replay/``, the run directory's ``RunDir.replay_dir``
    (``tests/cli/test_rundir.py`` checks that the two agree).
    """
    return Path(manifest).parent / "replay"


def prune_chunks(folder: str | os.PathLike, manifests: Iterable[str | os.PathLike]) -> list[Path]:
    """Delete the chunk files in ``folder`` that none of ``manifests`` lists; returns them.

    Call it after the manifests that should survive are written (and old ones deleted).
    """
    keep: set[str] = set()
    for m in manifests:
        with open(m) as f:
            keep.update(c["file"] for e in json.load(f)["envs"] for c in e["chunks"])
    gone = []
    for p in sorted(Path(folder).glob("env*_*_*.npz")):
        if p.name not in keep:
            p.unlink(missing_ok=True)
            gone.append(p)
    return gone


class Replay:
    """Per-env ring buffers of steps, sampled as uniform fixed-length chunks.

    Args:
        capacity: Total steps kept (split evenly over the envs).
        n_envs: Number of parallel environments writing to it.
        fields: Per-step fields by name (must include ``is_first``).
        seed: Seed of the sampler's random generator.
    """

    def __init__(
        self, capacity: int, n_envs: int, fields: dict[str, FieldSpec], seed: int | None = None
    ) -> None:
        if "is_first" not in fields:
            raise ValueError("Replay needs an 'is_first' field")
        self.n_envs = n_envs
        self.cap = max(1, capacity // n_envs)
        self.fields = dict(fields)
        self._data: dict[str, np.ndarray] | None = None  # built on first use (:attr:`data`)
        self.pos = np.zeros(n_envs, dtype=np.int64)
        self.count = np.zeros(n_envs, dtype=np.int64)
        #: Steps ever added per env (the newest step of env ``e`` is number ``total[e] - 1``).
        self.total = np.zeros(n_envs, dtype=np.int64)
        self.rng = np.random.default_rng(seed)
        self._chunks: dict[str, tuple[int, int, int]] = {}  # chunk files of this history: env, start, n
        self._chunk_folder: Path | None = None

    @property
    def data(self) -> dict[str, np.ndarray]:
        """The ring buffers, ``(n_envs, capacity / n_envs, *shape)`` per field.

        Built on first use, not in ``__init__``: an agent loaded only to act (a zoo agent, a
        weights file) never stores a step, and a 1M-step replay of camera frames is gigabytes.
        """
        if self._data is None:
            n = self.n_envs
            self._data = {
                k: np.full((n, self.cap, *s.shape), s.default, dtype=np.dtype(s.dtype))
                if s.default != 0
                else np.zeros((n, self.cap, *s.shape), dtype=np.dtype(s.dtype))
                for k, s in self.fields.items()
            }
        return self._data

    def __len__(self) -> int:
        return int(self.count.sum())

    def add(self, step: dict[str, np.ndarray], envs: np.ndarray | None = None) -> None:
        """Append one step per env.

        Args:
            step: Arrays (len(envs), *shape) by field name; missing fields get their default.
            envs: Indices of the envs the rows belong to (default: all, in order).
        """
        envs = np.arange(self.n_envs) if envs is None else np.asarray(envs)
        if envs.size == 0:
            return
        unknown = set(step) - set(self.fields)
        if unknown:
            raise KeyError(f"Unknown replay field(s) {sorted(unknown)}; registered: {sorted(self.fields)}")
        pos = self.pos[envs]
        data = self.data
        for name, spec in self.fields.items():
            arr = data[name]
            if name in step:
                arr[envs, pos] = np.asarray(step[name]).reshape(len(envs), *spec.shape)
            else:
                arr[envs, pos] = spec.default
        self.pos[envs] = (pos + 1) % self.cap
        self.count[envs] = np.minimum(self.count[envs] + 1, self.cap)
        self.total[envs] += 1

    def can_sample(self, length: int) -> bool:
        """Whether some env buffer holds at least ``length`` steps."""
        return bool((self.count >= length).any())

    def sample(self, batch: int, length: int) -> dict[str, np.ndarray]:
        """Sample ``batch`` chunks of ``length`` consecutive steps uniformly over valid start positions.

        Returns:
            Arrays (batch, length, *shape) by field name; ``is_first[:, 0]`` is True.
        """
        starts_per_env = np.maximum(self.count - length + 1, 0)
        total = starts_per_env.sum()
        if total == 0:
            raise ValueError(f"Replay holds no chunk of {length} steps yet (sizes {self.count.tolist()})")
        flat = self.rng.integers(0, total, size=batch)
        edges = np.cumsum(starts_per_env)
        env = np.searchsorted(edges, flat, side="right")
        offset = flat - (edges[env] - starts_per_env[env])
        oldest = (self.pos[env] - self.count[env]) % self.cap
        idx = (oldest[:, None] + offset[:, None] + np.arange(length)[None]) % self.cap
        out = {k: v[env[:, None], idx] for k, v in self.data.items()}
        out["is_first"][:, 0] = True
        return out

    # ----- persistence -----
    def _meta(self) -> dict[str, Any]:
        return {
            "cap": self.cap,
            "n_envs": self.n_envs,
            "fields": {k: asdict(v) for k, v in self.fields.items()},
        }

    def _check_meta(self, meta: dict[str, Any], path: Path) -> None:
        mine = self._meta()
        if meta["n_envs"] != self.n_envs or set(meta["fields"]) != set(self.fields):
            raise ValueError(
                f"Replay at {path} has {meta['n_envs']} env(s) and fields {sorted(meta['fields'])}; "
                f"this agent has {self.n_envs} env(s) and fields {sorted(self.fields)}"
            )
        if meta["fields"] != json.loads(json.dumps(mine["fields"])):
            raise ValueError(f"Replay at {path} stores its fields with other shapes or dtypes than this")

    def _positions(self, env: int, start: int, stop: int) -> np.ndarray:
        """Ring positions of env ``env``'s steps number ``start`` ... ``stop - 1``."""
        return (self.pos[env] - self.total[env] + np.arange(start, stop)) % self.cap

    def save(self, path: str | os.PathLike) -> Path:
        """Write the replay to ``path`` (one compressed .npz file) atomically (temporary, then rename)."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(".npz")
        arrays = {f"data__{k}": v for k, v in self.data.items()}
        meta = np.array(json.dumps(self._meta()))
        return atomic_write(
            path,
            lambda f: np.savez_compressed(
                f, pos=self.pos, count=self.count, total=self.total, meta=meta, **arrays
            ),
        )

    def load(self, path: str | os.PathLike) -> None:
        """Replace the contents by a replay written by :meth:`save` (same fields and env count)."""
        path = Path(path)
        if not path.exists() and path.with_suffix(".npz").exists():
            path = path.with_suffix(".npz")
        if not path.exists():
            raise FileNotFoundError(f"No replay file at {path}; write one with save_replay(path) first")
        with np.load(path, allow_pickle=False) as f:
            meta = json.loads(str(f["meta"]))
            self._check_meta(meta, path)
            # straight from the file: no default-filled buffers built first only to be replaced
            self._data = {k: np.array(f[f"data__{k}"]) for k in self.fields}
            self.cap = int(meta["cap"])
            self.pos = np.array(f["pos"])
            self.count = np.array(f["count"])
            self.total = np.array(f["total"]) if "total" in f else self.count.copy()
        self._chunks, self._chunk_folder = {}, None

    def save_chunks(self, manifest: str | os.PathLike, chunk: int = CHUNK_STEPS) -> Path:
        """Write the replay incrementally: new chunks in ``replay/`` beside ``manifest``, then ``manifest``.

        Each env's steps are cut at multiples of ``chunk``; a chunk that an earlier call of this
        buffer already wrote (or that :meth:`load_chunks` read) is listed again, not rewritten. The
        files of older manifests are left alone: delete the ones no manifest needs with
        :func:`prune_chunks`.

        Args:
            manifest: The manifest to write (JSON).
            chunk: Steps per env in one chunk file.

        Returns:
            The manifest's path.
        """
        manifest = Path(manifest)
        folder = chunk_dir(manifest)
        folder.mkdir(parents=True, exist_ok=True)
        if self._chunk_folder != folder.resolve():
            self._chunks, self._chunk_folder = {}, folder.resolve()
        envs = []
        for e in range(self.n_envs):
            total, count = int(self.total[e]), int(self.count[e])
            entries = []
            for k in range((total - count) // chunk, -(-total // chunk)):
                lo, hi = max(k * chunk, total - count), min((k + 1) * chunk, total)
                name = self._covering_chunk(e, lo, hi)
                if name is None:
                    name = f"env{e}_{lo:012d}_{hi - lo:07d}.npz"
                    idx = self._positions(e, lo, hi)
                    atomic_write(
                        folder / name,
                        lambda f, idx=idx, e=e: np.savez_compressed(
                            f, **{k_: v[e, idx] for k_, v in self.data.items()}
                        ),
                    )
                    self._chunks[name] = (e, lo, hi - lo)
                offset = lo - self._chunks[name][1]
                entries.append({"file": name, "start": lo, "n": hi - lo, "offset": offset})
            envs.append({"total": total, "count": count, "chunks": entries})
        body = {"format": _MANIFEST_FORMAT, "chunk": chunk, **self._meta(), "envs": envs}
        return atomic_write(manifest, lambda f: f.write((json.dumps(body, indent=1) + "\n").encode()))

    def _covering_chunk(self, env: int, lo: int, hi: int) -> str | None:
        for name, (e, start, n) in self._chunks.items():
            if e == env and start <= lo and hi <= start + n:
                return name
        return None

    def load_chunks(self, manifest: str | os.PathLike) -> None:
        """Replace the contents by the replay a :meth:`save_chunks` manifest lists.

        Raises:
            FileNotFoundError: The manifest or one of its chunk files is missing.
            ValueError: The manifest does not fit this buffer (env count, fields, capacity) or a
                chunk file does not hold what the manifest says.
        """
        manifest = Path(manifest)
        with open(manifest) as f:
            body = json.load(f)
        if body.get("format") != _MANIFEST_FORMAT:
            raise ValueError(f"{manifest} is not a replay manifest of format {_MANIFEST_FORMAT}")
        self._check_meta(body, manifest)
        if int(body["cap"]) != self.cap:
            raise ValueError(f"Replay at {manifest} holds {body['cap']} steps per env; this agent {self.cap}")
        folder = chunk_dir(manifest)
        total = np.array([int(e["total"]) for e in body["envs"]], dtype=np.int64)
        count = np.array([int(e["count"]) for e in body["envs"]], dtype=np.int64)
        if len(total) != self.n_envs or (count > self.cap).any() or (count > total).any():
            raise ValueError(f"{manifest}: step counts do not fit {self.n_envs} env(s) of {self.cap} steps")
        plan = []
        for e, env in enumerate(body["envs"]):
            at = int(total[e] - count[e])
            for c in env["chunks"]:
                start, n, off = int(c["start"]), int(c["n"]), int(c["offset"])
                m = _CHUNK_NAME.match(c["file"])
                if start != at or m is None or int(m.group(1)) != e or not 0 <= off <= int(m.group(3)) - n:
                    raise ValueError(f"{manifest}: chunk {c['file']} does not continue env {e} at step {at}")
                plan.append((e, c["file"], start, n, off, int(m.group(3))))
                at += n
            if at != total[e]:
                raise ValueError(f"{manifest}: env {e} chunks end at step {at}, not {int(total[e])}")
        # Fill in place (a second buffer of a paper-sized replay would double its memory); a bad
        # chunk file leaves the buffer empty rather than half-loaded.
        self.total, self.count, self.pos = total, count, total % self.cap
        self._chunks, self._chunk_folder = {}, folder.resolve()
        try:
            for k, spec in self.fields.items():
                self.data[k][...] = spec.default
            for e, name, start, n, off, file_n in plan:
                idx = self._positions(e, start, start + n)
                with np.load(folder / name, allow_pickle=False) as f:
                    for k, spec in self.fields.items():
                        arr = f[k]
                        if arr.shape != (file_n, *spec.shape) or arr.dtype != np.dtype(spec.dtype):
                            raise ValueError(f"{folder / name}: field {k} is {arr.dtype}{arr.shape}")
                        self.data[k][e, idx] = arr[off : off + n]
                self._chunks[name] = (e, start - off, file_n)
        except BaseException:
            self.total, self.count, self.pos = (np.zeros(self.n_envs, dtype=np.int64) for _ in range(3))
            self._chunks = {}
            raise
