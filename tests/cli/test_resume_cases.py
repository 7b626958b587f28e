"""`train --resume` does what it says: re-selects a lost checkpoint, honours --steps, refuses what differs."""

import errno
import json
import shutil

import pytest
import torch
import yaml
from click.testing import CliRunner

from cli.main import cli
from cli.rundir import RunDir, read_csv
from town_gym.atomic_write import atomic_write

STATE = ["--set", "env.observation=state"]


def _invoke(args):
    return CliRunner().invoke(cli, [str(a) for a in args])


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A PPO run trained to 256 steps, validated at 128 and 256, every checkpoint kept."""
    out = tmp_path_factory.mktemp("trained") / "ppo"
    args = ["train", "--algo", "ppo", "--budget", "debug", "--steps", "256", "--eval-every", "128"]
    res = _invoke([*args, *STATE, "--set", "keep_all_checkpoints=true", "--out", out, "--no-progress"])
    assert res.exit_code == 0, res.output
    return out


@pytest.fixture
def rd(trained, tmp_path):
    shutil.copytree(trained, tmp_path / "ppo")
    return RunDir(tmp_path / "ppo")


def _resume(rd, *extra):
    return _invoke(["train", "--algo", "ppo", "--resume", "--out", rd.root, "--no-progress", *extra])


def _last_line(res):
    return res.output.strip().splitlines()[-1]


def test_resume_reselects_among_the_checkpoints_that_exist(rd):
    selected, step = rd.selected_checkpoint()
    other = ({128, 256} - {step}).pop()
    selected.unlink()
    res = _resume(rd)
    assert res.exit_code == 0, res.output
    assert f"{selected} is missing: selected step {other}" in res.output
    assert rd.selected_checkpoint() == (rd.checkpoint(other), other) and rd.status() == "trained"
    assert json.loads(rd.selection_json.read_text())["final"] is True
    res = _invoke(["eval", rd.root, "--episodes", "1", "--towns", "Town03", "--no-progress"])
    assert res.exit_code == 0, res.output  # the loop of eval -> train --resume -> "nothing to do" is gone
    rd.checkpoint(other).unlink()
    res = _resume(rd)
    assert res.exit_code == 1 and "no validated checkpoint is left" in _last_line(res), res.output
    assert str(rd.selection_json) in _last_line(res)


def test_resume_with_steps_trains_longer(rd):
    res = _resume(rd, "--steps", "384")
    assert res.exit_code == 0, res.output
    assert "budget 256 -> 384 steps" in res.output and f"resuming {rd.root} from step 256" in res.output
    assert [int(r["step"]) for r in read_csv(rd.selection_csv)] == [128, 256, 384]
    assert rd.read_config()["steps"] == 384 and rd.status() == "trained"
    res = _resume(rd, "--steps", "128")
    assert res.exit_code == 2 and "--steps 128 is below what" in res.output and "step 384" in res.output


def test_resume_refuses_options_that_differ_from_the_config(rd):
    before = rd.config.read_bytes()
    res = _resume(rd, "--steps", "2048", "--set", "steps=4096", "--budget", "cpu", "--eval-every", "128")
    assert res.exit_code == 2, res.output
    assert "--set steps=4096" in res.output and "--budget cpu (config.yaml: debug)" in res.output
    assert "--eval-every" not in res.output  # the same as config.yaml's
    assert rd.config.read_bytes() == before and rd.status() == "trained"


@pytest.mark.parametrize(
    "key, value, needles",
    [
        ("steps", "lots", ("steps must be an integer >= 1, got 'lots'",)),
        ("seed", "two", ("seed must be an integer, got 'two'",)),
        ("keep_all_checkpoints", "sometimes", ("keep_all_checkpoints must be true or false",)),
    ],
)
def test_a_bad_config_value_names_the_file_and_key(rd, key, value, needles):
    cfg = yaml.safe_load(rd.config.read_text())
    rd.set_status("training", from_step=128)  # as a killed run leaves it
    status = rd.status_file.read_bytes()
    rd.config.write_text(yaml.safe_dump({**cfg, key: value}, sort_keys=False))
    res = _invoke(["train", "--algo", "ppo", "--seed", "2", "--resume", "--out", rd.root, "--no-progress"])
    assert res.exit_code == 1, res.output
    line = _last_line(res)
    assert f"{rd.config}: unreadable run config" in line and all(n in line for n in needles), line
    assert rd.status_file.read_bytes() == status


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a machine without CUDA")
def test_a_device_edited_into_the_config_is_blamed_on_the_config(rd):
    cfg = yaml.safe_load(rd.config.read_text())
    rd.config.write_text(yaml.safe_dump({**cfg, "device": "cuda"}, sort_keys=False))
    rd.set_status("training", from_step=128)
    res = _resume(rd)
    line = _last_line(res)
    assert res.exit_code == 1 and f"{rd.config}" in line and "device cuda: no CUDA GPU" in line, line
    assert "--device" not in line


def test_a_bad_selected_step_names_the_file_and_key(rd):
    sel = json.loads(rd.selection_json.read_text())
    rd.selection_json.write_text(json.dumps({**sel, "selected_step": "abc"}))
    res = _invoke(["eval", rd.root, "--episodes", "1", "--no-progress"])
    line = _last_line(res)
    assert res.exit_code == 1 and f"{rd.selection_json}: unreadable selection record" in line, res.output
    assert "selected_step must be a step count, got 'abc'" in line


def test_a_full_disk_names_the_file(tmp_path):
    def write(f):
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OSError, match=r"No space left on device: '.*selection\.csv'"):
        atomic_write(tmp_path / "selection.csv", write)
    assert list(tmp_path.iterdir()) == []
