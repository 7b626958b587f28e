"""SIGKILL `train` at random and at the worst moments and resume: nothing is lost but the last interval.

The child (``tests/cli/fault_train.py``) is a debug-size DreamerV3 run on the state observation with
a checkpoint every 32 steps. It is killed while a checkpoint is being renamed into place, while a
replay chunk is being written, during a validation episode, and at a random moment; after every
kill ``train --resume`` must continue from the latest complete checkpoint (never further back than
one checkpoint interval from where the killed process was), and the finished run must have every
file readable and no temporary left.
"""

import csv
import json
import pickle
import random
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from cli.rundir import RunDir, is_temporary

ROOT = Path(__file__).resolve().parents[2]
HARNESS = Path(__file__).with_name("fault_train.py")
EVERY = 32
TRAIN = [
    "train", "--algo", "dreamer_std", "--budget", "debug", "--steps", "224", "--eval-every", str(EVERY),
    "--val-episodes", "1", "--set", "env.observation=state", "--set", "env.max_steps=60", "--no-progress",
]  # fmt: skip


def _child(out, mode, nth, resume, kill_after=None):
    args = [*TRAIN, "--out", str(out)] + (["--resume"] if resume else [])
    cmd = [sys.executable, str(HARNESS), mode, str(nth), "--", *args]
    env = {"PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"}
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if kill_after is not None:
        try:
            proc.wait(kill_after)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=300)
    return proc.returncode, stdout, stderr


def _reached(stdout, stderr):
    """Env steps the killed process had reached (its own report, else its last validation)."""
    m = re.search(r"KILLED step=(\d+)", stderr)
    vals = [int(s) for s in re.findall(r"\[val\] step (\d+)", stdout)]
    return int(m.group(1)) if m else max(vals, default=0)


def _check_files(rd):
    from cli.registry import get_algorithm

    algo = get_algorithm("dreamer_std").load()
    leftovers = [p for p in rd.root.rglob("*") if is_temporary(p)]
    assert not leftovers, leftovers
    for p in rd.root.rglob("*"):
        if not p.is_file():
            continue
        if p.suffix == ".json":
            json.loads(p.read_text())
        elif p.suffix == ".yaml":
            assert isinstance(yaml.safe_load(p.read_text()), dict)
        elif p.suffix == ".csv":
            rows = list(csv.reader(p.open()))
            if p.parent == rd.root:  # our own files, written atomically: every row complete
                assert rows and all(len(r) == len(rows[0]) for r in rows), p
        elif p.suffix == ".zip":
            algo.load(p)
        elif p.suffix == ".npz":
            with np.load(p) as f:
                [f[k] for k in f.files]
        elif p.suffix == ".pkl":
            pickle.loads(p.read_bytes())
    manifests = sorted(rd.checkpoints.glob("step_*.replay.json"))
    listed = {c["file"] for m in manifests for e in json.loads(m.read_text())["envs"] for c in e["chunks"]}
    on_disk = {p.name for p in (rd.checkpoints / "replay").iterdir()}
    assert listed == on_disk, "replay chunks no checkpoint lists (or missing ones)"
    assert {int(m.name.split(".")[0][5:]) for m in manifests} == set(rd.checkpoint_steps())


def _fault_run(tmp_path, faults):
    out = tmp_path / "run"
    rd = RunDir(out)
    resume_from = 0
    for i, (mode, nth, kill_after, expect) in enumerate(faults):
        rc, stdout, stderr = _child(out, mode, nth, resume=i > 0, kill_after=kill_after)
        if rc == 0:  # the random moment fell after the end: nothing left to test in this round
            assert rd.status() == "trained"
            break
        assert rc == -signal.SIGKILL, f"{mode}: rc {rc}\n{stderr[-3000:]}"
        reached = _reached(stdout, stderr)
        steps = rd.checkpoint_steps()
        latest = steps[-1] if steps else 0
        assert reached - latest <= EVERY, f"{mode}: reached {reached}, latest checkpoint {latest}"
        assert latest >= resume_from, "a kill lost a checkpoint an earlier run completed"
        resume_from = latest
        assert expect is None or latest == expect, f"{mode}: latest checkpoint {latest}, expected {expect}"
        if mode == "checkpoint":  # the half-done checkpoint leaves its temporary and side files behind
            assert any(is_temporary(p) for p in rd.checkpoints.iterdir())
    rc, stdout, stderr = _child(out, "none", 0, resume=True)
    assert rc == 0, stderr[-3000:]
    if resume_from and "already trained" not in stdout:  # a late kill can fall after the final status
        assert f"from step {resume_from}" in stdout, stdout
        assert "empty replay" not in stdout
    assert rd.status() == "trained" and json.loads(rd.selection_json.read_text())["final"]
    assert rd.checkpoint_steps()[-1] == 224
    # every checkpoint validated exactly once, a validation cut short by a kill included
    assert [int(r["step"]) for r in rd.read_selection_rows()] == list(range(EVERY, 225, EVERY))
    _check_files(rd)


def test_killed_at_the_worst_moments_and_resumed(tmp_path):
    random.seed(11)
    _fault_run(
        tmp_path,
        [
            ("checkpoint", 2, None, 32),  # renaming step_64.zip into place: resume from 32
            ("replay", 2, None, 64),  # writing the replay chunk of step 96: resume from 64
            ("validation", 1, None, 96),  # in the validation of step 96 (its checkpoint is complete)
            ("none", 0, random.uniform(4.0, 12.0), None),  # anywhere (startup, training, a write)
        ],
    )


@pytest.mark.slow
def test_killed_at_many_random_moments_and_resumed(tmp_path):
    random.seed(int(time.time()))
    _fault_run(tmp_path, [("none", 0, random.uniform(2.0, 10.0), None) for _ in range(8)])
