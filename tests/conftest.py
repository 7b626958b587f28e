import ctypes
import ctypes.util
import gc
import importlib.util
import os
from pathlib import Path

import pytest

# pygame must never try to open a real display in tests.
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
# The learner's tune_malloc (never trim, no mmap: faster updates in a training process) keeps
# every freed block of a long test process: with OpenCLIP and several learners in one process,
# `make test` peaked at 7.5 GB (2.6 GB without it, docs/benchmarks.md, "Test suite memory").
# Its own test runs it in a fresh process (tests/dreamer_plugin/test_agent.py).
os.environ.setdefault("DREAMER_TUNE_MALLOC", "0")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

_LIBC_NAME = ctypes.util.find_library("c")
_TRIM = getattr(ctypes.CDLL(_LIBC_NAME), "malloc_trim", None) if _LIBC_NAME else None  # glibc only


@pytest.fixture(autouse=True)
def _free_memory_after_each_test():
    """Collect each test's models and hand their memory back to the OS before the next test.

    An SB3/Dreamer model is a web of reference cycles (policy, env wrappers, callbacks, logger),
    so it outlives its test until the cyclic collector happens to run, and glibc keeps freed heap
    pages in the process. Without this, one worker of ``tests/dreamer_plugin/test_variants.py``
    grew by 0.3-0.5 GB per variant test to a 12.4 GB peak; with it the file peaks at about 2 GB
    (docs/benchmarks.md, "Test suite memory"). ``malloc_trim`` also hands back the free pages in
    the middle of the heap, which glibc's own trimming (the heap's top only) keeps.
    """
    yield
    gc.collect()
    if _TRIM is not None:
        _TRIM(0)


@pytest.fixture(scope="session")
def load_example():
    """A function that imports ``examples/<name>.py`` as a module (examples are scripts, not a package)."""

    def load(name: str):
        spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    return load
