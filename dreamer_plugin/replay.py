"""Uniform sequence replay with episode-start flags and registrable per-step fields.

Each vectorised env writes its own ring buffer, so the steps of one buffer are consecutive in
time from its oldest to its newest entry. A sampled chunk is a window of consecutive steps of one
buffer; steps where an episode begins carry ``is_first`` (written by the learner), and the first
step of every chunk gets ``is_first`` too, so the model never carries state across a boundary it
does not see. Any field (observations, actions, extras such as embeddings or labels) is stored
the same way, so adding a field never touches the sampler.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import asdict
from pathlib import Path

import numpy as np

from .world_model import FieldSpec

__all__ = ["Replay"]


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
        self.data = {
            k: np.full((n_envs, self.cap, *s.shape), s.default, dtype=np.dtype(s.dtype))
            if s.default != 0
            else np.zeros((n_envs, self.cap, *s.shape), dtype=np.dtype(s.dtype))
            for k, s in self.fields.items()
        }
        self.pos = np.zeros(n_envs, dtype=np.int64)
        self.count = np.zeros(n_envs, dtype=np.int64)
        self.rng = np.random.default_rng(seed)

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
        for name, spec in self.fields.items():
            arr = self.data[name]
            if name in step:
                arr[envs, pos] = np.asarray(step[name]).reshape(len(envs), *spec.shape)
            else:
                arr[envs, pos] = spec.default
        self.pos[envs] = (pos + 1) % self.cap
        self.count[envs] = np.minimum(self.count[envs] + 1, self.cap)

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
    def save(self, path: str | os.PathLike) -> Path:
        """Write the replay to ``path`` (a .npz file) atomically (temporary file, then rename)."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {
            "cap": self.cap,
            "n_envs": self.n_envs,
            "fields": {k: asdict(v) for k, v in self.fields.items()},
        }
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp.npz")
        os.close(fd)
        try:
            arrays = {f"data__{k}": v for k, v in self.data.items()}
            np.savez(tmp, pos=self.pos, count=self.count, meta=np.array(json.dumps(meta)), **arrays)
            os.replace(tmp, path)
        finally:
            if os.path.exists(tmp):
                os.remove(tmp)
        return path

    def load(self, path: str | os.PathLike) -> None:
        """Replace the contents by a replay written by :meth:`save` (same fields and env count)."""
        path = Path(path)
        if not path.exists() and path.with_suffix(".npz").exists():
            path = path.with_suffix(".npz")
        if not path.exists():
            raise FileNotFoundError(f"No replay file at {path}; write one with save_replay(path) first")
        with np.load(path, allow_pickle=False) as f:
            meta = json.loads(str(f["meta"]))
            if meta["n_envs"] != self.n_envs or set(meta["fields"]) != set(self.fields):
                raise ValueError(
                    f"Replay at {path} has {meta['n_envs']} env(s) and fields {sorted(meta['fields'])}; "
                    f"this agent "
                    f"has {self.n_envs} env(s) and fields {sorted(self.fields)}"
                )
            for k in self.fields:
                self.data[k] = np.array(f[f"data__{k}"])
            self.cap = int(meta["cap"])
            self.pos = np.array(f["pos"])
            self.count = np.array(f["count"])
