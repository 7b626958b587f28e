"""Every file the CLI reads back: a corrupt one gives one line naming it and what to do, exit 1, no traceback.

Also the smaller promises of the CLI: honest devices, strict --set types, the seed check, files
readable by others (umask), no empty run directory after a failed demo, no progress bar before an
eval error, and a report warning when runs were evaluated with different --episodes.
"""

import json
import os
import shutil
import stat

import pytest
import torch
import yaml
from click.testing import CliRunner

from cli import protocol
from cli.main import cli
from cli.rundir import RunDir, RunFileError, atomic_write_csv, read_csv, read_run_file

UMASK = 0o022


def _ok(args):
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, f"{res.output}\n{res.exception!r}"
    return res


def _fails(args, *needles):
    """The command exits non-zero with one error line holding ``needles``, and no traceback."""
    res = CliRunner().invoke(cli, args)
    assert res.exit_code != 0, res.output
    assert res.exception is None or isinstance(res.exception, SystemExit), repr(res.exception)
    assert "Traceback" not in res.output
    errors = [line for line in res.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1, res.output
    for n in needles:
        assert n in errors[0], errors[0]
    return errors[0]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """An evaluated PPO run and an evaluated DreamerV3 run (debug sizes, state observation)."""
    root = tmp_path_factory.mktemp("runs")
    old = os.umask(UMASK)
    try:
        for algo, extra in (("ppo", []), ("dreamer_std", ["--set", "env.observation=state"])):
            out = root / algo / "seed_2"
            _ok(["train", "--algo", algo, "--budget", "debug", "--out", str(out), "--no-progress", *extra])
            _ok(["eval", str(out), "--episodes", "1", "--towns", "Town03", "--no-progress"])
    finally:
        os.umask(old)
    return root


def _copy(runs, tmp_path, algo):
    dst = tmp_path / algo / "seed_2"
    shutil.copytree(runs / algo / "seed_2", dst)
    return RunDir(dst)


def _truncate(path, keep=200):
    path.write_bytes(path.read_bytes()[:keep])


@pytest.mark.parametrize("algo", ["ppo", "dreamer_std"])
def test_truncated_selected_checkpoint(runs, tmp_path, algo):
    rd = _copy(runs, tmp_path, algo)
    ckpt = rd.root / rd.read_selection()["checkpoint"]
    _truncate(ckpt)
    _fails(["eval", str(rd.root), "--episodes", "1", "--no-progress"], str(ckpt), "unreadable", "retrain")


@pytest.mark.parametrize(
    "name, content, needles",
    [
        ("config.yaml", "algo: [ppo\n", ("config.yaml", "unreadable run config", "--overwrite")),
        ("config.yaml", "just a string\n", ("config.yaml", "mapping")),
        ("selection.json", '{"selected_step": \n', ("selection.json", "selection record", "--resume")),
        ("selection.json", '{"rule": "x"}', ("selection.json", "selected_step")),
        ("status.json", '{"stat', ("status.json", "status record", "delete it")),
        ("status.json", '{"status": "done"}', ("status.json", "unknown status")),
    ],
)
def test_corrupt_json_and_yaml(runs, tmp_path, name, content, needles):
    rd = _copy(runs, tmp_path, "ppo")
    (rd.root / name).write_text(content)
    _fails(["eval", str(rd.root), "--episodes", "1", "--no-progress"], *needles)


def test_resume_with_corrupt_files(runs, tmp_path):
    rd = _copy(runs, tmp_path, "dreamer_std")
    last = rd.checkpoint_steps()[-1]
    args = ["train", "--algo", "dreamer_std", "--out", str(rd.root), "--resume", "--no-progress"]

    def resume_fails(*needles):
        rd.status_file.write_text('{"status": "training"}')  # as a killed run leaves it
        _fails(args, *needles)

    manifest = rd.checkpoints / f"step_{last}.replay.json"
    good = manifest.read_bytes()
    _truncate(manifest, 30)
    resume_fails(str(manifest), "unreadable replay", "delete it")
    manifest.write_bytes(good)
    chunk = rd.checkpoints / "replay" / json.loads(good)["envs"][0]["chunks"][-1]["file"]
    _truncate(chunk, 50)
    resume_fails(str(manifest), "unreadable replay")
    state = rd.checkpoints / f"step_{last}.resume.npz"
    _truncate(state, 10)
    resume_fails(str(state), "unreadable resume state")
    _truncate(rd.checkpoint(last))
    state.unlink()
    resume_fails(str(rd.checkpoint(last)), "unreadable checkpoint", "delete it")
    rd.selection_csv.write_text("step,success_pct\n128\n")
    resume_fails("selection.csv", "validation log")


def test_report_skips_unreadable_runs_and_reports_the_rest(runs, tmp_path):
    shutil.copytree(runs, tmp_path / "runs")
    bad = tmp_path / "runs" / "dreamer_std" / "seed_2" / "eval" / "episodes.csv"
    lines = bad.read_text().splitlines()
    bad.write_text("\n".join([lines[0], lines[1][: len(lines[1]) // 3]]) + "\n")  # a truncated row
    res = _ok(["report", str(tmp_path / "runs"), "--out", str(tmp_path / "rep")])
    warns = [line for line in res.output.splitlines() if line.startswith("warning:")]
    assert len(warns) == 1 and str(bad) in warns[0] and "eval" in warns[0], res.output
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "1 evaluated runs" in md and "unreadable" in md
    (tmp_path / "runs" / "ppo" / "seed_2" / "eval" / "aggregates.json").write_text("{")
    _fails(["report", str(tmp_path / "runs")], "no evaluated run", "2 unreadable run(s)")


def test_report_skips_a_run_whose_evaluation_record_is_corrupt(runs, tmp_path):
    shutil.copytree(runs, tmp_path / "runs")
    bad = RunDir(tmp_path / "runs" / "ppo" / "seed_2").eval_meta
    _truncate(bad, 20)
    res = _ok(["report", str(tmp_path / "runs"), "--out", str(tmp_path / "rep")])
    warns = [line for line in res.output.splitlines() if line.startswith("warning:")]
    assert len(warns) == 1 and f"{bad}: unreadable evaluation record" in warns[0], res.output
    assert "1 evaluated runs" in (tmp_path / "rep" / "report.md").read_text()


@pytest.mark.parametrize(
    "algo, file, edit, key",
    [
        ("ppo", "eval/aggregates.json", ("Town03", "success_pct", "high"), "Town03.success_pct"),
        ("dreamer_std", "config.yaml", ("seed", "two"), "seed"),
    ],
)
def test_report_skips_a_run_with_a_bad_value_naming_run_file_and_key(runs, tmp_path, algo, file, edit, key):
    shutil.copytree(runs, tmp_path / "runs")
    run = tmp_path / "runs" / algo / "seed_2"
    path = run / file
    if path.suffix == ".json":
        data = json.loads(path.read_text())
        data[edit[0]][edit[1]] = edit[2]
        path.write_text(json.dumps(data))
    else:
        data = yaml.safe_load(path.read_text())
        data[edit[0]] = edit[1]
        path.write_text(yaml.safe_dump(data))
    res = _ok(["report", str(tmp_path / "runs"), "--out", str(tmp_path / "rep")])
    warns = [line for line in res.output.splitlines() if line.startswith("warning:")]
    assert len(warns) == 1, res.output
    assert f"skipped run {run}: {path}" in warns[0] and f"{key} must be" in warns[0], warns[0]
    assert "1 evaluated runs" in (tmp_path / "rep" / "report.md").read_text()


def test_per_route_lists_only_routes_with_episodes(runs, tmp_path):
    shutil.copytree(runs, tmp_path / "runs")
    eps = tmp_path / "runs" / "dreamer_std" / "seed_2" / "eval" / "episodes.csv"
    rows = read_csv(eps)
    assert len({r["route"] for r in rows}) == 1
    rows = [{**r, "route": "R_other"} for r in rows]  # a route the other run never drove
    atomic_write_csv(eps, rows, list(rows[0]))
    _ok(["report", str(tmp_path / "runs"), "--out", str(tmp_path / "rep")])
    per_route = read_csv(tmp_path / "rep" / "per_route.csv")
    assert len(per_route) == 2 and all(int(r["episodes"]) > 0 for r in per_route), per_route
    assert "nan" not in (tmp_path / "rep" / "per_route.csv").read_text()


def test_a_csv_cut_inside_its_header_is_unreadable(tmp_path):
    path = tmp_path / "episodes.csv"
    path.write_text("town,route,succ")
    with pytest.raises(RunFileError, match=r"episodes.csv: unreadable .*header has no success, termination"):
        read_csv(path, required=("town", "route", "success", "termination"))


def test_report_warns_when_episode_counts_differ(runs, tmp_path):
    shutil.copytree(runs, tmp_path / "runs")
    _ok(
        [
            "eval",
            str(tmp_path / "runs" / "ppo" / "seed_2"),
            "--episodes",
            "2",
            "--towns",
            "Town03",
            "--no-progress",
        ]
    )
    res = _ok(["report", str(tmp_path / "runs"), "--out", str(tmp_path / "rep")])
    warns = [line for line in res.output.splitlines() if line.startswith("warning:")]
    assert len(warns) == 1 and "Town03" in warns[0] and "different --episodes (1/2)" in warns[0], res.output
    assert "different --episodes" in (tmp_path / "rep" / "report.md").read_text()


def test_read_run_file_names_the_file(tmp_path):
    with pytest.raises(RunFileError, match=r"x\.json: thing is missing; do this"):
        read_run_file(tmp_path / "x.json", lambda p: p.read_text(), "thing", "do this")
    (tmp_path / "x.json").write_text("{")
    with pytest.raises(RunFileError, match=r"x\.json: unreadable thing \(JSONDecodeError: .*\); do this"):
        read_run_file(tmp_path / "x.json", lambda p: json.loads(p.read_text()), "thing", "do this")


# --------------------------------------------------------------------------------------------
# devices


def test_cuda_without_a_gpu_is_an_error(tmp_path, monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    out = tmp_path / "run"
    for device in ("cuda", "cuda:1"):
        _fails(
            ["train", "--algo", "ppo", "--budget", "debug", "--device", device, "--out", str(out)],
            device,
            "cpu",
        )
        assert not out.exists()
    _fails(["train", "--algo", "ppo", "--device", "gpu0", "--out", str(out)], "gpu0", "not a torch device")


def test_the_device_used_is_recorded(runs):
    used = "cuda" if torch.cuda.is_available() else "cpu"  # the fixture trains with --device auto
    rd = RunDir(runs / "ppo" / "seed_2")
    assert json.loads(rd.status_file.read_text())["device"].startswith(used)
    assert json.loads((rd.eval_dir / "meta.json").read_text())["device"].startswith(used)


# --------------------------------------------------------------------------------------------
# --set types, seeds


@pytest.mark.parametrize(
    "setting, needles",
    [
        ("keep_all_checkpoints=maybe", ("keep_all_checkpoints", "true or false", "'maybe'")),
        ("algo.learning_rate=fast", ("algo.learning_rate='fast'", "expected float")),
        ("algo.n_steps=1.5", ("algo.n_steps=1.5", "expected int")),
        ("algo.normalize_advantage=3", ("algo.normalize_advantage=3", "expected bool")),
        ("algo.policy_kwargs=1", ("algo.policy_kwargs=1", "dict")),
    ],
)
def test_set_values_of_the_wrong_type_fail_before_the_run(tmp_path, monkeypatch, setting, needles):
    built = []
    monkeypatch.setattr(protocol, "prepare_run_dir", lambda *a, **k: built.append(a))
    out = tmp_path / "run"
    _fails(["train", "--algo", "ppo", "--budget", "debug", "--set", setting, "--out", str(out)], *needles)
    assert not built and not out.exists()


def test_dreamer_set_types_come_from_its_config():
    with pytest.raises(protocol.ConfigError, match="algo.deter=1.5 .* expected int"):
        protocol.make_run_config("sem_adv_aux", 2, "debug", sets=["algo.deter=1.5"])
    cfg = protocol.make_run_config(
        "sem_adv_aux", 2, "debug", sets=["algo.horizons=[1, 2]", "algo.lambda_sem=1"]
    )
    assert cfg.algo_kwargs["horizons"] == [1, 2]


def test_negative_seed():
    msg = _fails(["train", "--algo", "ppo", "--seed", "-1", "--budget", "debug"], "--seed", "-1")
    assert "-1000" not in msg
    _fails(["train", "--algo", "follower", "--seed", "-3"], "--seed", "-3")


# --------------------------------------------------------------------------------------------
# files others can read


def test_run_and_report_files_follow_the_umask(runs, tmp_path):
    old = os.umask(UMASK)
    try:
        _ok(["report", str(runs), "--out", str(tmp_path / "rep")])
    finally:
        os.umask(old)
    files = [p for p in [*runs.rglob("*"), *(tmp_path / "rep").rglob("*")] if p.is_file()]
    assert any(p.suffix == ".zip" for p in files) and any(p.name == "report.md" for p in files)
    wrong = [
        (str(p), oct(stat.S_IMODE(p.stat().st_mode)))
        for p in files
        if stat.S_IMODE(p.stat().st_mode) != 0o644
    ]
    assert not wrong


# --------------------------------------------------------------------------------------------
# demo and eval fail cleanly


def test_failed_demo_leaves_no_empty_directory(tmp_path, monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("simulated training failure")

    monkeypatch.setattr(protocol, "train", broken)
    out = tmp_path / "demo"
    train = ["demo", "--train", "--algo", "ppo", "--budget"]
    _fails([*train, "debug", "--out", str(out), "--no-progress"], "simulated")
    assert not out.exists()
    _fails([*train, "debug", "--seeds", "a", "--out", str(out)], "--seeds")
    _fails([*train, "nope", "--out", str(out)], "nope")
    assert not out.exists()


def test_eval_checks_towns_before_the_progress_bar(runs):
    run = str(runs / "ppo" / "seed_2")
    res = CliRunner().invoke(cli, ["eval", run, "--towns", "Town05"])
    assert res.exit_code != 0 and "source town" in res.output
    assert "%|" not in res.output and "eval:" not in res.output, res.output
    res = CliRunner().invoke(cli, ["eval", run, "--towns", "Town09"])
    assert res.exit_code != 0 and "Town09" in res.output and "%|" not in res.output
