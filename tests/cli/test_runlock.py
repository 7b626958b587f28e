"""One writer per run directory: the lock names its holder, dies with it, and a killed run resumes."""

import os
import signal
import socket
import subprocess
import sys
import time

import pytest
import yaml
from click.testing import CliRunner

from cli.main import cli
from cli.rundir import RunDir, read_csv
from cli.runlock import LockedError, read_holder, run_lock


def test_second_lock_fails_at_once_naming_the_holder(tmp_path):
    root = tmp_path / "run"
    first = run_lock(root).acquire()
    t0 = time.monotonic()
    with pytest.raises(LockedError) as e:
        run_lock(root).acquire()
    assert time.monotonic() - t0 < 1.0  # non-blocking
    msg = str(e.value)
    assert "\n" not in msg and str(root) in msg
    assert f"pid {os.getpid()} on host {socket.gethostname()}" in msg
    first.release()
    assert read_holder(RunDir(root).lock_file) is None  # a released lock names no holder
    with run_lock(root) as again:
        assert again.held and read_holder(RunDir(root).lock_file).pid == os.getpid()


def test_resume_of_a_missing_run_is_an_error(tmp_path):
    out = tmp_path / "missing"
    res = CliRunner().invoke(cli, ["train", "--algo", "ppo", "--resume", "--out", str(out), "--no-progress"])
    assert res.exit_code == 2
    assert "no run to resume (no such directory)" in res.output.strip().splitlines()[-1]
    assert not out.exists()
    out.mkdir()
    res = CliRunner().invoke(cli, ["train", "--algo", "ppo", "--resume", "--out", str(out), "--no-progress"])
    assert res.exit_code == 2 and "no run to resume (no config.yaml)" in res.output


def _wait_for(cond, timeout, proc):
    deadline = time.monotonic() + timeout
    while not cond():
        assert proc.poll() is None, f"train exited early with {proc.returncode}"
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.1)


def test_second_writer_fails_and_a_killed_run_resumes(tmp_path):
    out = tmp_path / "ppo"
    rd = RunDir(out)
    cmd = [sys.executable, "-m", "cli.main", "train", "--algo", "ppo", "--budget", "debug"]
    cmd += ["--steps", "100000", "--out", str(out), "--no-progress"]
    train = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_for(rd.selection_csv.is_file, 300, train)  # a first validated checkpoint
        holder = f"in use by pid {train.pid} on host {socket.gethostname()} (`town-gym train --algo ppo"
        for args in (
            ["train", "--algo", "ppo", "--resume", "--out", str(out), "--no-progress"],
            [
                "train",
                "--algo",
                "ppo",
                "--budget",
                "debug",
                "--overwrite",
                "--out",
                str(out),
                "--no-progress",
            ],
            ["eval", str(out), "--episodes", "1", "--no-progress"],
        ):
            res = CliRunner().invoke(cli, args)
            assert res.exit_code == 1, res.output
            assert holder in res.output.strip().splitlines()[-1], res.output
        assert rd.config.is_file()  # --overwrite did not delete the directory under its writer
    finally:
        train.send_signal(signal.SIGKILL)
        train.wait()
    # the kernel dropped the lock with the process; resume from the latest complete checkpoint. The
    # kill can cut that checkpoint's validation short (checkpoint written, selection row not yet):
    # then the resumed run validates it again, so the start is the latest checkpoint, validated or not.
    start = rd.checkpoint_steps()[-1]
    validated = sorted(set(rd.checkpoint_steps()) & {int(r["step"]) for r in read_csv(rd.selection_csv)})
    assert validated and validated[-1] in (start, start - 128)
    cfg = yaml.safe_load(rd.config.read_text())
    cfg["steps"] = start + 128  # one more validation instead of the 100K budget
    rd.config.write_text(yaml.safe_dump(cfg, sort_keys=False))
    res = CliRunner().invoke(cli, ["train", "--algo", "ppo", "--resume", "--out", str(out), "--no-progress"])
    assert res.exit_code == 0, res.output
    assert f"resuming {out} from step {start}" in res.output
    assert [int(r["step"]) for r in read_csv(rd.selection_csv)] == list(range(128, start + 129, 128))
    assert rd.status() == "trained" and read_holder(rd.lock_file) is None


def test_video_does_not_write_into_a_run_another_process_holds(tmp_path):
    out = tmp_path / "fol"
    assert CliRunner().invoke(cli, ["train", "--algo", "follower", "--out", str(out)]).exit_code == 0
    with run_lock(out):
        res = CliRunner().invoke(cli, ["video", str(out), "--episodes", "1"])
    assert res.exit_code == 1 and f"run directory {out} is in use by pid {os.getpid()}" in res.output
    assert not (out / "videos").exists()


def test_ctrl_c_ends_train_with_one_line_and_130(tmp_path, monkeypatch):
    from cli import protocol

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(protocol, "train", interrupted)
    out = tmp_path / "ppo"
    args = ["train", "--algo", "ppo", "--budget", "debug", "--out", str(out), "--no-progress"]
    before = signal.getsignal(signal.SIGTERM)  # another library of the test process may hold one
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 130, res.output
    assert "train: interrupted by Ctrl-C" in res.output and "Aborted!" not in res.output
    assert signal.getsignal(signal.SIGTERM) is before  # the command's handler is gone again


def test_sigterm_releases_the_lock_and_still_ends_by_the_signal(tmp_path):
    out = tmp_path / "ppo"
    rd = RunDir(out)
    cmd = [sys.executable, "-m", "cli.main", "train", "--algo", "ppo", "--budget", "debug"]
    cmd += ["--steps", "100000", "--out", str(out), "--no-progress"]
    train = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_for(rd.selection_csv.is_file, 300, train)
        assert read_holder(rd.lock_file).pid == train.pid
        train.send_signal(signal.SIGTERM)
        assert train.wait(timeout=60) == -signal.SIGTERM  # a parent (the sweep) sees the signal
    finally:
        if train.poll() is None:
            train.kill()
            train.wait()
    assert read_holder(rd.lock_file) is None, rd.lock_file.read_text()  # no dead holder named
