"""``--budget``: several merge left to right, ``--preset`` still works with one warning line, and a
run directory written before the rename (``preset:`` in its ``config.yaml``) resumes, evaluates and
reports as before."""

import json

import pytest
import yaml
from click.testing import CliRunner

from cli import protocol
from cli.main import cli
from cli.rundir import RunDir

TINY = ["--steps", "128", "--eval-every", "128", "--val-episodes", "1", "--no-progress"]


def _ok(res):
    assert res.exit_code == 0, f"{res.output}\n{res.exception!r}"
    return res


def test_budgets_merge_left_to_right_on_the_command_line():
    both = protocol.make_run_config("ppo", 2, "cpu,debug")
    assert both.budget == "cpu,debug" and both.steps == 256 and both.algo_kwargs["n_steps"] == 64
    assert protocol.make_run_config("ppo", 2, ["cpu", "debug"]) == both
    assert protocol.make_run_config("ppo", 2, "debug,cpu").steps == 300000


@pytest.mark.parametrize(
    "args, needles",
    [
        (["--budget", "debug,huge"], ("unknown budget 'huge'", "valid: paper, cpu")),
        (["--budget", " , "], ("--budget is empty",)),
        (["--budget", "debug", "--preset", "debug"], ("old name of --budget", "--budget only")),
    ],
)
def test_bad_budgets_fail_in_one_line(tmp_path, args, needles):
    out = tmp_path / "run"
    res = CliRunner().invoke(cli, ["train", "--algo", "ppo", "--out", str(out), *args])
    assert res.exit_code == 2, res.output
    for needle in needles:
        assert needle in res.output
    assert not out.exists()


def test_preset_is_a_deprecated_alias_with_one_warning_line(tmp_path):
    out = tmp_path / "run"
    args = ["train", "--algo", "ppo", "--preset", "debug", "--out", str(out), *TINY]
    res = _ok(CliRunner().invoke(cli, args))
    warning = "warning: --preset is deprecated; use --budget (it takes the same names)"
    assert res.stderr.splitlines() == [warning]
    cfg = yaml.safe_load((out / "config.yaml").read_text())
    assert cfg["budget"] == "debug" and "preset" not in cfg
    two = ["--budget", "cpu", "--budget", "debug", "--out", str(tmp_path / "two")]
    res = _ok(CliRunner().invoke(cli, ["train", "--algo", "ppo", *two, *TINY]))
    assert res.stderr == "" and "budget cpu,debug" in res.output
    assert yaml.safe_load((tmp_path / "two" / "config.yaml").read_text())["budget"] == "cpu,debug"
    assert "--preset" not in CliRunner().invoke(cli, ["train", "--help"]).output  # hidden: --budget only


def _as_written_before_the_rename(rd: RunDir) -> None:
    """Rewrite ``config.yaml`` key for key as the code before budgets wrote it (``preset`` third)."""
    cfg = yaml.safe_load(rd.config.read_text())
    old = {("preset" if k == "budget" else k): v for k, v in cfg.items()}
    assert list(old)[:3] == ["algo", "seed", "preset"]
    rd.config.write_text(yaml.safe_dump(old, sort_keys=False))


def test_a_run_written_before_the_rename_resumes_evaluates_and_reports(tmp_path):
    root = tmp_path / "runs"
    out = root / "ppo" / "seed_2"
    runner = CliRunner()
    _ok(runner.invoke(cli, ["train", "--algo", "ppo", "--budget", "debug", "--out", str(out), *TINY]))
    rd = RunDir(out)
    # the old run stopped at its first validation, half way through its 256 steps
    _as_written_before_the_rename(rd)
    cfg = yaml.safe_load(rd.config.read_text())
    rd.config.write_text(yaml.safe_dump({**cfg, "steps": 256}, sort_keys=False))
    rd.set_status("training", from_step=0)
    old_text = rd.config.read_text()
    assert protocol.RunConfig.from_dict(yaml.safe_load(old_text)).budget == "debug"

    res = _ok(runner.invoke(cli, ["train", "--algo", "ppo", "--seed", "2", "--out", str(out), "--resume",
                                  "--no-progress"]))
    assert "resuming" in res.output and "from step 128" in res.output
    assert [int(r["step"]) for r in rd.read_selection_rows()] == [128, 256]
    assert rd.read_selection()["final"] is True
    _ok(runner.invoke(cli, ["eval", str(out), "--episodes", "1", "--no-progress"]))
    res = _ok(runner.invoke(cli, ["report", str(root)]))
    assert "PPO (SB3)" in (root / "report" / "report.md").read_text(), res.output
    assert rd.config.read_text() == old_text  # the run's record is read, never rewritten
    assert json.loads(rd.status_file.read_text())["status"] == "evaluated"


def test_an_old_config_with_both_names_is_refused():
    cfg = protocol.make_run_config("ppo", 2, "debug").to_dict()
    with pytest.raises(protocol.ConfigError, match="both 'budget' and its old name 'preset'"):
        protocol.RunConfig.from_dict({**cfg, "preset": "debug"})
