"""Shared fixtures of the dreamer_plugin tests."""

import threading

import numpy as np
import pytest
import torch

from dreamer_plugin.auxiliary.clip_targets import OpenClipEmbedder


class MemoEmbedder(OpenClipEmbedder):
    """The random-init ViT-B-32, run once per distinct frame (the small test envs repeat their frames)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.memo = {}

    def embed(self, frames):
        frames = np.asarray(frames)
        frames = frames[None] if frames.ndim == 3 else frames
        keys = [f.tobytes() + bytes(str(f.shape), "ascii") for f in frames]
        new = [i for i, k in enumerate(keys) if k not in self.memo]
        if new:
            for i, row in zip(new, super().embed(frames[new]), strict=True):
                self.memo[keys[i]] = row
        return np.stack([self.memo[k] for k in keys])


@pytest.fixture(autouse=True, scope="session")
def one_torch_thread():
    """One torch thread for the package's tests (the agent leaves the thread count to its caller)."""
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)


@pytest.fixture(scope="module")
def make_memo_clip():
    """Build memoising random-init OpenCLIP embedders, with one torch thread for the module."""
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield lambda batch_size: MemoEmbedder(pretrained=None, batch_size=batch_size)
    torch.set_num_threads(old)


class RecordingEmbedder:
    """Wraps an embedder and keeps a copy of every batch of frames it was given (``frames``).

    It also keeps the name of the thread of every call (``threads``) and, with ``fail_on=k``,
    raises on the k-th call.
    """

    def __init__(self, inner, fail_on=None):
        self.inner, self.frames, self.threads, self.fail_on = inner, [], [], fail_on

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def embed(self, frames):
        self.frames.append(np.array(frames, copy=True))
        self.threads.append(threading.current_thread().name)
        if self.fail_on is not None and len(self.threads) == self.fail_on:
            raise RuntimeError("embedding failed on purpose")
        return self.inner.embed(frames)


@pytest.fixture
def recording_clip(make_memo_clip):
    """A memoising random-init OpenCLIP embedder (batch 16) that records the frames it embeds.

    Set it as ``agent.auxiliaries._embedder`` (``set_embedder`` checks the type; the wrapper only
    records the calls).
    """
    return RecordingEmbedder(make_memo_clip(batch_size=16))


@pytest.fixture
def wrap_recording():
    """Wrap any embedder in a :class:`RecordingEmbedder`: ``wrap_recording(inner, fail_on=None)``."""
    return RecordingEmbedder
