"""The one atomic file write of the project: a temporary file next to the target, fsync, rename.

Every file that must never be seen half-written (run files, checkpoints, replay chunks and their
manifest, caches of built towns and rasters, route files, plots) goes through :func:`atomic_write`,
so a crash at any moment leaves either the old file or the new one under the final name, and at
worst a temporary named by :func:`temporary_path` that :func:`is_temporary` recognises (the CLI
deletes those, ``cli.rundir.RunDir.remove_temporaries``). It lives in ``town_gym``, the package
every other one imports, because it needs neither torch nor the CLI.
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any


def temporary_path(path: str | os.PathLike) -> Path:
    """A fresh temporary name next to ``path``: ``.<name>.<random>.tmp``."""
    path = Path(path)
    return path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")


def is_temporary(path: str | os.PathLike) -> bool:
    """Whether ``path`` is named like a temporary of :func:`atomic_write`."""
    name = Path(path).name
    return name.startswith(".") and name.endswith(".tmp")


def atomic_write(path: str | os.PathLike, write: Callable[[IO[bytes]], Any]) -> Path:
    """Call ``write(f)`` on a temporary file next to ``path``, fsync it, then rename it to ``path``.

    The temporary is created with ``open`` (not ``mkstemp``, which makes it 0600 whatever the
    umask says), so the final file's mode follows the process's umask like any other file. On any
    error, a ``KeyboardInterrupt`` included, the temporary is removed and the error re-raised; an
    ``OSError`` that names no file (a full disk: ``[Errno 28]``) is raised again naming ``path``.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_path(path)
    try:
        with open(tmp, "xb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as e:
        tmp.unlink(missing_ok=True)
        if isinstance(e, OSError) and e.filename is None and e.errno is not None:
            raise type(e)(e.errno, e.strerror, str(path)) from e
        raise
    return path
