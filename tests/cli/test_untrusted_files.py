"""No run file runs code when read: crafted payloads for every loader, and the older formats still load."""

import json
import os
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from click.testing import CliRunner

from cli import resume
from cli.main import cli
from cli.rundir import RunDir
from dreamer_plugin.agent import load_weights

LEGACY = Path(__file__).parent / "data" / "legacy"


class Payload:
    """Unpickling this calls ``os.system``, which writes a marker file: the attack the loaders refuse."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


def _legacy_dreamer(tmp_path) -> RunDir:
    out = tmp_path / "dreamer_std"
    shutil.copytree(LEGACY / "dreamer_std", out)
    return RunDir(out)


def _invoke(args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def test_a_crafted_legacy_resume_pickle_is_refused_without_running(tmp_path):
    rd = _legacy_dreamer(tmp_path)
    marker = tmp_path / "pwned"
    state = resume.side_file(rd, 64, resume.LEGACY_RESUME_SUFFIX)
    state.write_bytes(pickle.dumps({"format": 1, "rng": Payload(marker)}))
    res = _invoke(["train", "--algo", "dreamer_std", "--resume", "--out", rd.root, "--no-progress"])
    assert res.exit_code == 1, res.output
    line = res.output.strip().splitlines()[-1]
    assert f"{state}: unreadable resume state" in line and "refused posix.system" in line, line
    assert not marker.exists()


def test_a_crafted_resume_archive_is_refused_without_running(tmp_path):
    marker = tmp_path / "pwned"
    path = tmp_path / "step_1.resume.npz"
    with open(path, "wb") as f:  # an object array: numpy would unpickle it if allowed to
        np.savez(f, __tree__=np.array([Payload(marker)], dtype=object))
    with pytest.raises(ValueError, match="allow_pickle"):
        resume.read_state(path)
    assert not marker.exists()


def test_a_crafted_dreamer_checkpoint_is_refused_without_running(tmp_path):
    marker = tmp_path / "pwned"
    for fmt in (2, 3):  # the legacy allowlist does not let it through either
        path = tmp_path / f"evil_{fmt}.zip"
        torch.save({"format": fmt, "config": Payload(marker)}, path)
        with pytest.raises(pickle.UnpicklingError, match="posix.system"):
            load_weights(path)
    assert not marker.exists()
    rd = _legacy_dreamer(tmp_path)
    torch.save({"format": 2, "config": Payload(marker)}, rd.checkpoint(64))
    res = _invoke(["train", "--algo", "dreamer_std", "--resume", "--out", rd.root, "--no-progress"])
    assert res.exit_code == 1 and f"{rd.checkpoint(64)}: unreadable checkpoint" in res.output, res.output
    assert not marker.exists()


@pytest.mark.parametrize("where", ["../elsewhere/step_64.zip", "/tmp/step_64.zip"])
def test_a_selected_checkpoint_outside_the_run_is_refused(tmp_path, where):
    rd = _legacy_dreamer(tmp_path)
    sel = json.loads(rd.selection_json.read_text())
    rd.set_status("trained", steps=64)
    rd.selection_json.write_text(json.dumps({**sel, "checkpoint": where}))
    res = _invoke(["eval", rd.root, "--episodes", "1", "--no-progress"])
    assert res.exit_code == 1, res.output
    line = res.output.strip().splitlines()[-1]
    assert f"{rd.selection_json}: unreadable selection record" in line, line
    assert f"checkpoint {where!r} lies outside the run directory" in line


def test_legacy_resume_pickles_load_as_data():
    for algo in ("ppo", "recurrent_ppo"):
        state = resume.read_state(LEGACY / f"{algo}_step_128.resume.pkl")
        assert state["step"] == 128 and len(state["episodes"]) == 2
        assert isinstance(state["rng"]["torch"], torch.Tensor) and state["rng"]["torch"].dtype == torch.uint8
        assert isinstance(state["rng"]["numpy"][1], np.ndarray)
    lstm = state["lstm"]
    assert type(lstm).__name__ == "RNNStates" and isinstance(lstm.pi[0], torch.Tensor)


def test_resume_state_round_trips_as_data(tmp_path):
    state = resume.read_state(LEGACY / "recurrent_ppo_step_128.resume.pkl")
    path = tmp_path / "step_128.resume.npz"
    resume.write_state(path, state)
    back = resume.read_state(path)
    assert type(back["lstm"]) is type(state["lstm"])
    assert torch.equal(back["lstm"].vf[1], state["lstm"].vf[1])
    assert back["rng"]["python"] == state["rng"]["python"]
    assert torch.equal(back["rng"]["torch"], state["rng"]["torch"])
    assert [ep["actions"] for ep in back["episodes"]] == [ep["actions"] for ep in state["episodes"]]
    assert type(back["episodes"][0]["actions"][0]) is type(state["episodes"][0]["actions"][0])


def test_a_run_of_the_old_formats_resumes_reading_only_data(tmp_path, monkeypatch):
    rd = _legacy_dreamer(tmp_path)
    loads = []
    real_load = torch.load

    def recording_load(*args, **kwargs):
        loads.append(kwargs.get("weights_only"))
        return real_load(*args, **kwargs)

    monkeypatch.setattr(torch, "load", recording_load)
    res = _invoke(["train", "--algo", "dreamer_std", "--resume", "--out", rd.root, "--no-progress"])
    assert res.exit_code == 0, res.output
    assert f"resuming {rd.root} from step 64" in res.output
    assert "no replay" not in res.output and "no resume state" not in res.output
    assert loads and all(w is True for w in loads), loads
    assert rd.status() == "trained" and rd.checkpoint_steps() == [64, 128]
    assert resume.side_file(rd, 128, resume.RESUME_SUFFIX).is_file()  # new checkpoints: data only
    assert load_weights(rd.checkpoint(128))["format"] == 3
