"""`train --overwrite` replaces one run's own files, and only once the new run has a checkpoint."""

from click.testing import CliRunner

from cli import protocol
from cli.main import cli
from cli.rundir import RunDir

PPO = ["train", "--algo", "ppo", "--budget", "debug", "--no-progress", "--set", "env.observation=state"]


def _invoke(args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def _follower(out):
    res = _invoke(["train", "--algo", "follower", "--out", out])
    assert res.exit_code == 0, res.output
    return RunDir(out)


def _tree(root):
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.name != "run.lock")


def test_overwrite_refuses_a_folder_that_is_not_a_run(tmp_path):
    out = tmp_path / "ow"
    _follower(out / "other_run")
    (out / "notes.txt").write_text("mine")
    before = _tree(out)
    res = _invoke([*PPO, "--out", out, "--overwrite"])
    assert res.exit_code == 2, res.output
    assert "holds other runs (other_run)" in res.output
    assert _tree(out) == before
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "todo.txt").write_text("mine")
    res = _invoke([*PPO, "--out", tmp_path / "notes", "--overwrite"])
    assert res.exit_code == 2 and "not a run directory (no config.yaml) and holds todo.txt" in res.output
    assert (tmp_path / "notes" / "todo.txt").read_text() == "mine"


def test_overwrite_refuses_a_folder_of_runs(tmp_path):
    runs = tmp_path / "runs"
    for s in (2, 3):
        _follower(runs / "follower" / f"seed_{s}")
    _follower(runs)  # even a run directory that has runs inside it
    before = _tree(runs)
    res = _invoke([*PPO, "--out", runs, "--overwrite"])
    assert res.exit_code == 2 and "follower/seed_2, follower/seed_3" in res.output, res.output
    assert _tree(runs) == before


def test_a_failed_overwrite_puts_the_old_run_back(tmp_path):
    out = tmp_path / "run"
    rd = _follower(out)
    (out / "eval").mkdir()
    (out / "eval" / "aggregates.json").write_text("{}")
    (out / "notes.txt").write_text("mine")
    before = {p: (out / p).read_bytes() for p in _tree(out) if (out / p).is_file()}
    res = _invoke([*PPO, "--out", out, "--overwrite", "--set", "algo.learning_rate=-1"])
    assert res.exit_code == 1, res.output
    assert {p: (out / p).read_bytes() for p in _tree(out) if (out / p).is_file()} == before
    assert rd.read_config()["algo"] == "follower" and not rd.replaced.exists()


def test_overwrite_replaces_the_run_at_its_first_checkpoint(tmp_path, monkeypatch):
    out = tmp_path / "run"
    rd = _follower(out)
    (out / "notes.txt").write_text("mine")
    seen = []
    real = protocol.ValidationCallback.validate

    def validate(self, step):
        seen.append(rd.replaced.is_dir())  # before the first checkpoint the old run is kept aside
        return real(self, step)

    monkeypatch.setattr(protocol.ValidationCallback, "validate", validate)
    res = _invoke([*PPO, "--out", out, "--overwrite", "--steps", "256", "--eval-every", "128"])
    assert res.exit_code == 0, res.output
    assert seen == [True, False]
    assert rd.read_config()["algo"] == "ppo" and rd.status() == "trained"
    assert (out / "notes.txt").read_text() == "mine" and not rd.replaced.exists()


def test_an_overwrite_killed_before_its_first_checkpoint_is_undone_by_the_next_train(tmp_path):
    out = tmp_path / "run"
    rd = _follower(out)
    cfg = protocol.follower_config(7)
    protocol.prepare_run_dir(out, cfg, overwrite=True)  # then SIGKILL: no checkpoint, old run aside
    assert rd.replaced.is_dir() and rd.read_config()["seed"] == 7
    res = _invoke(["train", "--algo", "follower", "--seed", "2", "--resume", "--out", out])
    assert res.exit_code == 0, res.output
    assert "the run it replaced is back in place" in res.output
    assert rd.read_config()["seed"] == 2 and not rd.replaced.exists() and rd.status() == "trained"


def test_a_kill_while_setting_aside_moves_everything_back(tmp_path):
    out = tmp_path / "run"
    rd = _follower(out)
    before = _tree(out)
    (out / ".replacing").mkdir()  # the kill fell between two renames of set_aside
    (out / "status.json").rename(out / ".replacing" / "status.json")
    assert rd.recover_replaced() is not None
    assert _tree(out) == before
