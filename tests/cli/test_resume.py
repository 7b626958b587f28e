"""`train --resume` goes on as if never stopped: on-policy SB3 bit for bit, DreamerV3 with its replay."""


import numpy as np
import pytest
import torch

from cli import protocol, registry, resume
from cli.rundir import RunDir, atomic_write_csv


class Killed(BaseException):
    """Stands in for SIGKILL right after a checkpoint (BaseException: nothing may catch it)."""


def _run(root, algo, sets, kill_after=None, monkeypatch=None):
    cfg = protocol.make_run_config(algo, 2, "debug", sets=sets)
    rd = protocol.prepare_run_dir(root, cfg)
    if kill_after is not None:
        real = protocol.ValidationCallback.validate

        def validate_then_die(self, step):
            row = real(self, step)
            if step >= kill_after:
                raise Killed
            return row

        with monkeypatch.context() as m, pytest.raises(Killed):
            m.setattr(protocol.ValidationCallback, "validate", validate_then_die)
            protocol.train(rd, progress_bar=False)
    return rd


def _contents(buf):
    """Step counts and every field's steps, oldest first (env 0)."""
    idx = buf._positions(0, int(buf.total[0] - buf.count[0]), int(buf.total[0]))
    return buf.total.copy(), {k: v[0, idx].copy() for k, v in buf.data.items()}


def _weights(algo, path):
    return registry.get_algorithm(algo).load().load(str(path), device="cpu").policy.state_dict()


@pytest.mark.parametrize("algo", ["ppo", pytest.param("a2c", marks=pytest.mark.slow), "recurrent_ppo"])
def test_on_policy_resume_equals_an_uninterrupted_run(tmp_path, monkeypatch, algo):
    sets = ["n_envs=2", "steps=384", "env.observation=state"]
    whole = _run(tmp_path / "whole", algo, sets)
    protocol.train(whole, progress_bar=False)
    cut = _run(tmp_path / "cut", algo, sets, kill_after=128, monkeypatch=monkeypatch)
    assert 128 in cut.checkpoint_steps() and cut.status() == "training"
    state = resume.read_state(resume.side_file(cut, 128, resume.RESUME_SUFFIX))
    assert any(ep["actions"] for ep in state["episodes"]), "the kill should fall inside an episode"
    log = []
    protocol.train(cut, progress_bar=False, echo=log.append)
    assert "resuming" in log[0] and "from step 128" in log[0]
    a, b = _weights(algo, whole.checkpoint(384)), _weights(algo, cut.checkpoint(384))
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k
    rows_a, rows_b = whole.read_selection_rows(), cut.read_selection_rows()
    for ra, rb in zip(rows_a, rows_b, strict=True):
        assert {k: ra[k] for k in ra if k != "wall_s"} == {k: rb[k] for k in rb if k != "wall_s"}


def test_dreamer_resume_continues_with_the_killed_runs_replay(tmp_path, monkeypatch):
    sets = ["steps=192", "eval_every=64", "env.observation=state"]
    seen = {}
    real_save = resume.save_checkpoint

    def save_and_remember(rd, step, model):
        seen[step] = _contents(model.replay_buffer)
        return real_save(rd, step, model)

    monkeypatch.setattr(resume, "save_checkpoint", save_and_remember)
    rd = _run(tmp_path / "dreamer", "dreamer_std", sets, kill_after=128, monkeypatch=monkeypatch)
    assert 128 in rd.checkpoint_steps() and set(seen) == {64, 128}
    at_start = {}
    real_start = protocol.ValidationCallback._on_training_start

    def on_start(self):  # the resumed run, before its first step
        at_start["steps"] = self.model.num_timesteps
        at_start["replay"] = _contents(self.model.replay_buffer)
        return real_start(self)

    monkeypatch.setattr(protocol.ValidationCallback, "_on_training_start", on_start)
    protocol.train(rd, progress_bar=False)
    assert at_start["steps"] == 128
    total, data = at_start["replay"]
    assert total.tolist() == seen[128][0].tolist() and len(data["reward"]) > 100
    for k, v in seen[128][1].items():
        np.testing.assert_array_equal(data[k], v, err_msg=k)
    assert RunDir(rd.root).status() == "trained"


def test_a_run_killed_in_its_last_validation_validates_that_checkpoint_on_resume(tmp_path, monkeypatch):
    rd = _run(tmp_path, "ppo", ["n_envs=2", "steps=256", "env.observation=state"])
    real = protocol.ValidationCallback.validate

    def save_then_die(self, step):
        if step == 256:  # the checkpoint is complete, its validation row never written
            resume.save_checkpoint(self.rd, step, self.model)
            raise Killed
        return real(self, step)

    with monkeypatch.context() as m, pytest.raises(Killed):
        m.setattr(protocol.ValidationCallback, "validate", save_then_die)
        protocol.train(rd, progress_bar=False)
    assert rd.checkpoint_steps() == [128, 256] and [int(r["step"]) for r in rd.read_selection_rows()] == [128]
    rows = rd.read_selection_rows()
    rows[0]["wall_s"] = "86400.0"  # as if the first process had trained for a day
    atomic_write_csv(rd.selection_csv, rows, protocol.SELECTION_FIELDS)
    log = []
    protocol.train(rd, progress_bar=False, echo=log.append)
    assert "from step 256" in log[0]
    rows = rd.read_selection_rows()
    assert [int(r["step"]) for r in rows] == [128, 256]
    assert 86400.0 < float(rows[1]["wall_s"]) < 86400.0 + 600  # wall time from the run's start
    assert rd.status() == "trained"
