"""OpenCLIP targets in batches: camera frames queued as they enter replay, embedded a batch at a time.

Embedding every step's frame on its own costs one OpenCLIP forward pass per environment step.
:class:`ClipTargetQueue` instead keeps each stored frame with its replay slot (env row, position)
and embeds ``clip_batch_size`` of them in one pass, then writes the targets into the replay field
``clip_embed``. With ``clip_pipeline`` a full batch is embedded in the process's one OpenCLIP
thread while the agent acts and learns; its targets enter replay when the next batch is queued or
at any flush, a fixed point of the run, so runs stay reproducible. Until then the newest steps
carry no target (an all-zero row), and the semantic loss skips them.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

import numpy as np

from .module import CLIP_FIELD

__all__ = ["ClipTargetQueue"]

#: frames (N, H, W, 3) uint8 -> their OpenCLIP embeddings (N, 512)
Embed = Callable[[np.ndarray], np.ndarray]


class ClipTargetQueue:
    """Frames of stored steps waiting for their OpenCLIP targets.

    Args:
        batch_size: Frames per OpenCLIP forward pass (``AuxConfig.clip_batch_size``).
        pipeline: Embed each full batch in the background thread (``AuxConfig.clip_pipeline``).
    """

    def __init__(self, batch_size: int, pipeline: bool) -> None:
        self.batch_size = int(batch_size)
        self.pipeline = bool(pipeline)
        self._pending: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._inflight: tuple[np.ndarray, np.ndarray, Future] | None = None

    @property
    def queued(self) -> int:
        """Frames waiting to be embedded (not counting a batch in the background)."""
        return sum(len(rows) for rows, _, _ in self._pending)

    def push(
        self, replay: Any, embed: Embed, rows: np.ndarray, positions: np.ndarray, frames: np.ndarray
    ) -> None:
        """Queue the frames just stored at replay ``(rows, positions)``; embed once a batch is full.

        A batch is full at ``batch_size`` frames, or at the replay's capacity if that is smaller
        (no slot is overwritten before its target is written).
        """
        self._pending.append((rows, positions, frames))
        if self.queued < min(self.batch_size, replay.cap):
            return
        if not self.pipeline:
            self.flush(replay, embed)
            return
        # pipelined: the previous batch's targets land now, this batch is embedded in the background
        self.collect(replay)
        rows, positions, frames = self._take()
        self._inflight = (rows, positions, _clip_worker().submit(embed, frames))

    def collect(self, replay: Any) -> int:
        """Wait for the batch being embedded in the background (if any) and write it into replay.

        Returns:
            The number of targets written.
        """
        inflight, self._inflight = self._inflight, None
        if inflight is None:
            return 0
        rows, positions, future = inflight
        embeds = future.result()  # re-raises an error of the embedding here, in the agent's thread
        replay.data[CLIP_FIELD][rows, positions] = embeds
        return len(embeds)

    def flush(self, replay: Any, embed: Embed) -> int:
        """Write the background batch, then embed every queued frame now and write it too.

        Returns:
            The number of targets written.
        """
        written = self.collect(replay)
        if not self._pending:
            return written
        rows, positions, frames = self._take()
        replay.data[CLIP_FIELD][rows, positions] = embed(frames)
        return written + len(frames)

    def _take(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The queued (replay rows, positions, frames), concatenated; empties the queue."""
        pending, self._pending = self._pending, []
        return tuple(np.concatenate(part) for part in zip(*pending, strict=True))  # type: ignore[return-value]


_CLIP_WORKER: ThreadPoolExecutor | None = None


def _clip_worker() -> ThreadPoolExecutor:
    """The process's one OpenCLIP thread (``clip_pipeline``); PyTorch releases the GIL in its ops."""
    global _CLIP_WORKER
    if _CLIP_WORKER is None:
        _CLIP_WORKER = ThreadPoolExecutor(max_workers=1, thread_name_prefix="openclip")
    return _CLIP_WORKER
