"""The one atomic file write: all or nothing under the final name, no temporary left, umask mode."""

import os
import stat

import pytest

from town_gym.atomic_write import atomic_write, is_temporary, temporary_path


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "a" / "run.json"
    atomic_write(target, lambda f: f.write(b"old"))

    def half_then_fail(f):
        f.write(b"ne")
        raise KeyboardInterrupt  # a Ctrl-C in the middle of a write

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, half_then_fail)
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in target.parent.iterdir()) == ["run.json"]


def test_writes_create_folders_replace_the_file_and_follow_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        target = atomic_write(tmp_path / "x" / "y" / "f.bin", lambda f: f.write(b"1"))
        atomic_write(target, lambda f: f.write(b"22"))
    finally:
        os.umask(old)
    assert target.read_bytes() == b"22"
    assert stat.S_IMODE(target.stat().st_mode) == 0o644


def test_temporary_names_are_recognised_and_fresh(tmp_path):
    a, b = temporary_path(tmp_path / "step_5.zip"), temporary_path(tmp_path / "step_5.zip")
    assert a != b and a.parent == tmp_path
    assert is_temporary(a) and not is_temporary(tmp_path / "step_5.zip")
