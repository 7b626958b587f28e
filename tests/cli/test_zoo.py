"""The model zoo: every shipped agent loads (sha256 checked) and drives; bad names and damaged files
fail in one line; `zoo:NAME` works where a run directory does; export writes a card whose numbers
come back (slow: the shipped cards' held-out numbers under `town-gym eval zoo:NAME`)."""

import json
import shutil

import numpy as np
import pytest
from click.testing import CliRunner

from cli import environment, zoo
from cli.evaluation import EpisodeSpec, ModelActor, check_observation_space, run_episode
from cli.main import cli
from dreamer_plugin.weights import sha256_of

ENTRIES = zoo.entries()
NAMES = [e.name for e in ENTRIES]


def _one_error_line(res) -> str:
    assert res.exit_code != 0, res.output
    lines = [ln for ln in res.output.strip().splitlines() if ln.startswith("Error")]
    assert len(lines) == 1, res.output
    return lines[0]


def test_the_zoo_ships_a_dreamer_agent_and_a_ppo_baseline_and_every_card_within_the_size_limits():
    assert {e.card["algo"] for e in ENTRIES} >= {"dreamer_std", "ppo"}, NAMES
    total = 0
    for e in ENTRIES:
        size = e.weights.stat().st_size
        assert size < zoo.MAX_FILE_BYTES
        total += sum(p.stat().st_size for p in e.folder.rglob("*") if p.is_file())
        for f in (zoo.CARD_MD, zoo.CURVE_PNG, "config.yaml", "selection.csv", "eval/episodes.csv"):
            assert (e.folder / f).is_file(), f"{e.name}: {f}"
        md = (e.folder / zoo.CARD_MD).read_text()
        assert e.card["command"] in md and e.card["commit"] in md and e.sha256 in md
    assert total < zoo.MAX_TOTAL_BYTES


@pytest.mark.parametrize("name", NAMES)
def test_every_zoo_agent_loads_with_its_sha256_and_drives_an_episode(name):
    entry = zoo.get("zoo:" + name)
    assert sha256_of(entry.weights) == entry.sha256
    model = zoo.load("zoo:" + name, device="cpu")
    env = environment.make_env(environment.HELD_OUT_ENV_ID, {**entry.env_settings(), "max_steps": 40})
    try:
        check_observation_space(model.observation_space, env.observation_space)
        rec = run_episode(env, ModelActor(model), EpisodeSpec("Town03", "R0", 7))
    finally:
        env.close()
    assert rec["steps"] >= 1 and rec["termination"]
    action, _ = model.predict(env.observation_space.sample(), deterministic=True)
    assert 0 <= int(np.asarray(action).reshape(-1)[0]) < 147


def test_zoo_lists_every_agent_as_a_table_and_as_json():
    res = CliRunner().invoke(cli, ["zoo", "--json"])
    assert res.exit_code == 0, res.output
    listed = json.loads(res.output)
    assert [a["name"] for a in listed] == NAMES
    for a in listed:
        assert list(a) == list(zoo.LISTED_KEYS)
        assert a["observation"] in ("state", "camera", "birdview", "dict") and a["map"] in (
            "builtin",
            "carla",
        )
        assert set(a["heldout_success_pct"]) == {"Town03", "Town04"}
        assert sha256_of(a["file"]) == a["sha256"]
    res = CliRunner().invoke(cli, ["zoo"])
    assert res.exit_code == 0, res.output
    assert all(n in res.output for n in NAMES) and "Town04 %" in res.output


@pytest.mark.parametrize(
    "args",
    [
        ["eval", "zoo:nope"],
        ["video", "zoo:nope"],
        ["report", "zoo:nope"],
        ["drive", "--agent", "zoo:nope"],
        ["demo", "--agent", "zoo:nope"],
    ],
)
def test_a_bad_zoo_name_is_one_line_listing_the_valid_names(args, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    line = _one_error_line(CliRunner().invoke(cli, args))
    assert "unknown zoo agent 'zoo:nope'" in line
    assert all(f"zoo:{n}" in line for n in NAMES)
    assert not any(tmp_path.iterdir())  # nothing written
    with pytest.raises(zoo.ZooError, match="valid: zoo:"):
        zoo.load("zoo:nope")


def test_a_damaged_weights_file_is_one_line_error(tmp_path, monkeypatch):
    entry = ENTRIES[0]
    shutil.copytree(entry.folder, tmp_path / "agents" / entry.name)
    weights = tmp_path / "agents" / entry.name / entry.card["file"]
    blob = bytearray(weights.read_bytes())
    blob[-1] ^= 0xFF  # one bit pattern of one weight
    weights.write_bytes(bytes(blob))
    monkeypatch.setattr(zoo, "ZOO_DIR", tmp_path / "agents")
    with pytest.raises(zoo.ZooError, match="sha256 .* differs"):
        zoo.load("zoo:" + entry.name)
    monkeypatch.chdir(tmp_path)
    line = _one_error_line(CliRunner().invoke(cli, ["eval", f"zoo:{entry.name}", "--episodes", "1"]))
    assert "differs from the card's" in line and "reinstall" in line
    assert not (tmp_path / "runs").exists()  # no copy of a damaged agent


def test_a_workspace_is_an_evaluated_run_directory_reused_while_the_weights_match(tmp_path):
    entry = ENTRIES[0]
    rd = zoo.workspace("zoo:" + entry.name, tmp_path)
    assert rd.root == tmp_path / entry.name and rd.status() == "evaluated"
    assert rd.read_aggregates() == entry.card["eval"]["aggregates"]
    assert zoo.recorded_sha256(rd) == entry.sha256
    (rd.root / "mine.txt").write_text("kept")
    assert zoo.workspace("zoo:" + entry.name, tmp_path) == rd and (rd.root / "mine.txt").is_file()
    other = tmp_path / "x" / entry.name
    other.mkdir(parents=True)
    (other / "config.yaml").write_text("algo: ppo\nseed: 1\n")
    with pytest.raises(zoo.ZooError, match="is not a copy of zoo agent"):
        zoo.workspace("zoo:" + entry.name, tmp_path / "x")


def test_export_writes_a_card_whose_numbers_come_back(tmp_path, monkeypatch):
    from cli.evaluation import load_selected_actor
    from cli.main import run_eval, run_train
    from cli.rundir import RunDir

    monkeypatch.chdir(tmp_path)
    run = tmp_path / "ppo"
    quiet = {"progress": False, "echo": lambda s: None}
    run_train("ppo", 3, budget="debug", sets=["env.map=builtin"], out=run, **quiet)
    run_eval(run, ["Town03"], 2, "cpu", False, echo=lambda s: None)
    cmd = f"town-gym train --algo ppo --seed 3 --budget debug --set env.map=builtin --out {run}"
    res = CliRunner().invoke(
        cli,
        [
            "zoo",
            "export",
            str(run),
            "--name",
            "t_ppo",
            "--commit",
            "abc1234",
            "--command",
            cmd,
            "--dest",
            "z",
        ],
    )
    assert res.exit_code == 0, res.output
    monkeypatch.setattr(zoo, "ZOO_DIR", tmp_path / "z")
    entry = zoo.get("zoo:t_ppo")
    card = entry.card
    assert (card["algo"], card["observation"], card["map"], card["seed"], card["commit"]) == (
        "ppo",
        "state",
        "builtin",
        3,
        "abc1234",
    )
    assert card["command"] == cmd and card["sha256"] == sha256_of(entry.weights)
    assert card["heldout_success_pct"] == {"Town03": RunDir(run).read_aggregates()["Town03"]["success_pct"]}
    # the zoo's model acts as the checkpoint does
    original = load_selected_actor(RunDir(run), RunDir(run).read_config(), device="cpu")[0].model
    shipped = zoo.load("zoo:t_ppo", device="cpu")
    obs = np.stack([original.observation_space.sample() for _ in range(16)])
    assert np.array_equal(
        original.predict(obs, deterministic=True)[0], shipped.predict(obs, deterministic=True)[0]
    )
    # the card's numbers come back from `town-gym eval zoo:NAME`
    res = CliRunner().invoke(
        cli, ["eval", "zoo:t_ppo", "--towns", "Town03", "--episodes", "2", "--no-progress"]
    )
    assert res.exit_code == 0, res.output
    again = RunDir(tmp_path / "runs" / "zoo" / "t_ppo").read_aggregates()
    assert again == card["eval"]["aggregates"]
    # export refuses an existing name, a bad name and an unevaluated run, in one line each
    for args, msg in (
        (["--name", "t_ppo"], "exists; pass --overwrite"),
        (["--name", "Bad Name"], "zoo name 'Bad Name'"),
    ):
        res = CliRunner().invoke(
            cli, ["zoo", "export", str(run), *args, "--commit", "a", "--command", "c", "--dest", "z"]
        )
        assert msg in _one_error_line(res)
    shutil.rmtree(run / "eval")
    res = CliRunner().invoke(
        cli, ["zoo", "export", str(run), "--name", "t2", "--commit", "a", "--command", "c", "--dest", "z"]
    )
    assert "no held-out evaluation" in _one_error_line(res)
    assert not (tmp_path / "z" / "t2").exists()


@pytest.mark.parametrize(
    "observation, algo_kwargs, label, noted",
    [
        ("dict", {"encoder_keys": "state", "decoder_keys": "state"}, "state", True),
        ("dict", {"encoder_keys": "camera"}, "camera", True),
        ("dict", {"encoder_keys": ".*"}, "dict", False),  # reads both: the env's name stays
        ("dict", {}, "dict", False),  # an SB3 MultiInputPolicy reads every entry
        ("camera", {"encoder_keys": "state"}, "camera", False),
    ],
)
def test_a_card_names_the_observation_the_agent_acts_on(observation, algo_kwargs, label, noted):
    from cli.registry import acting_observation
    from cli.report import run_label

    got, note = acting_observation(observation, algo_kwargs)
    assert got == label
    assert bool(note) is noted
    if noted:
        assert "dict" in note and label in note
    # the report labels the run the same way
    cfg = {"algo": "sem_adv_aux", "display": "Sem", "env": {"observation": observation}}
    cfg["algo_kwargs"] = algo_kwargs
    assert run_label(cfg) == f"Sem [{label}]"


def test_a_dreamer_run_exports_and_its_zoo_agent_acts_and_scores_as_the_checkpoint(tmp_path, monkeypatch):
    import torch

    from cli.evaluation import load_selected_actor
    from cli.main import run_eval, run_train
    from cli.rundir import RunDir

    monkeypatch.chdir(tmp_path)
    run = tmp_path / "std"
    quiet = {"progress": False, "echo": lambda s: None}
    sets = ["env.observation=state", "env.map=builtin"]
    run_train("dreamer_std", 0, budget="debug", sets=sets, out=run, **quiet)
    run_eval(run, ["Town04"], 1, "cpu", False, echo=lambda s: None)
    cmd = "town-gym train --algo dreamer_std --budget debug --seed 0 " + " ".join(f"--set {s}" for s in sets)
    res = CliRunner().invoke(
        cli,
        ["zoo", "export", str(run), "--name", "t_std", "--commit", "abc1234", "--command", cmd,
         "--dest", "z"],
    )
    assert res.exit_code == 0, res.output
    monkeypatch.setattr(zoo, "ZOO_DIR", tmp_path / "z")
    card = zoo.get("zoo:t_std").card
    assert (card["algo"], card["observation"], card["format"]) == ("dreamer_std", "state", "dreamer_plugin")
    # weights only: the shipped model's tensors are the selected checkpoint's, and it acts the same
    original = load_selected_actor(RunDir(run), RunDir(run).read_config(), device="cpu")[0].model
    shipped = zoo.load("zoo:t_std", device="cpu")
    assert type(shipped) is type(original)
    a, b = original.policy.state_dict(), shipped.policy.state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    args = ["eval", "zoo:t_std", "--towns", "Town04", "--episodes", "1", "--no-progress"]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output
    assert RunDir(tmp_path / "runs" / "zoo" / "t_std").read_aggregates() == card["eval"]["aggregates"]


def test_drive_shows_a_zoo_agent_headless(tmp_path, monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.chdir(tmp_path)
    name = zoo.best().name
    res = CliRunner().invoke(
        cli,
        [
            "drive",
            "--agent",
            f"zoo:{name}",
            "--town",
            "Town04",
            "--route",
            "R1",
            "--max-steps",
            "5",
            "--fps",
            "1000",
        ],
    )
    assert res.exit_code == 0, res.output


def test_write_gif_keeps_frames_size_and_loops(tmp_path):
    from PIL import Image

    from cli.drive import write_gif

    frames = [np.zeros((90, 160, 3), np.uint8) for _ in range(6)]
    for i, f in enumerate(frames):  # a white block moving right
        f[30:60, 20 * i : 20 * i + 30] = 255
    path = write_gif(frames, tmp_path / "a.gif", fps=10, width=80)
    with Image.open(path) as im:
        assert (
            im.size == (80, 45) and im.n_frames == 6 and im.info["loop"] == 0 and im.info["duration"] == 100
        )


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_each_cards_held_out_numbers_come_back(name, tmp_path, monkeypatch):
    from cli.evaluation import EVAL_SEED

    entry = zoo.get(name)
    ev = entry.card["eval"]
    assert ev["eval_seed"] == EVAL_SEED  # the seed `town-gym eval` uses
    monkeypatch.chdir(tmp_path)
    args = ["eval", f"zoo:{name}", "--episodes", str(ev["episodes_per_town"]), "--no-progress"]
    res = CliRunner().invoke(cli, args + (["--deterministic"] if ev["deterministic"] else []))
    assert res.exit_code == 0, res.output
    got = json.loads((tmp_path / "runs" / "zoo" / name / "eval" / "aggregates.json").read_text())
    for town, agg in ev["aggregates"].items():
        assert got[town]["successes"] == agg["successes"], town
        assert got[town]["distance_km"] == pytest.approx(agg["distance_km"], rel=1e-6)


def test_the_card_curve_marks_where_each_resumed_process_starts(tmp_path):
    from cli.rundir import RunDir

    rd = RunDir(tmp_path / "run")
    for sub in ("", "resume_60000/", "resume_20000/"):
        (rd.logs / sub).mkdir(parents=True, exist_ok=True)
        (rd.logs / sub / "progress.csv").write_text("time/total_timesteps\n1\n")
    # training order, the first process's log first: its window restarts at each resume
    assert [step for step, _ in rd.resumed_progress_logs()] == [20000, 60000]
    resumed = [rd.resume_logs(n) / "progress.csv" for n in (20000, 60000)]
    assert rd.progress_logs() == [rd.progress_csv, *resumed]


def _entry(name, observation, heldout, source=100.0):
    card = {"name": name, "observation": observation, "source_success_pct": source,
            "heldout_success_pct": {"Town03": heldout, "Town04": heldout}}
    return zoo.ZooEntry(folder=None, card=card)


def test_the_demo_shows_a_camera_agent_only_once_it_completes_held_out_routes():
    state, camera_fails = _entry("state", "state", 80.0), _entry("cam0", "camera", 0.0, source=75.0)
    # a camera agent that drives only its source towns does not displace a state agent that drives
    assert zoo.best([state, camera_fails]).name == "state"
    # one that completes held-out routes comes first, even below the state agent's success
    assert zoo.best([state, camera_fails, _entry("cam5", "camera", 5.0)]).name == "cam5"
    # today's zoo: the camera agent is 0 % held-out, so the demo shows the best state agent
    shipped = zoo.best()
    assert shipped.card["observation"] == "state" and shipped.heldout_mean == max(
        e.heldout_mean for e in ENTRIES
    )


def test_the_demo_shows_the_best_agent_and_names_the_camera_agent_it_passed_over(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = ["demo", "--episodes", "1", "--video-seconds", "1", "--no-progress"]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output
    shown = zoo.best()
    assert f"agent: zoo:{shown.name} " in res.output
    cameras = [e for e in ENTRIES if e.card["observation"] == "camera"]
    if shown.card["observation"] != "camera" and cameras:  # a camera agent ships, at 0 % held-out
        assert f"--agent zoo:{zoo.best(cameras).name}` shows one" in res.output
    assert list((tmp_path / "runs" / "demo" / "videos").glob("*.gif"))
    # the report holds this demo's agent and the follower, not what an earlier demo left beside them
    other = next(e for e in ENTRIES if e.card["display"] != shown.card["display"])
    zoo.workspace(zoo.PREFIX + other.name, tmp_path / "runs" / "demo")  # an evaluated run, as a demo leaves
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output
    report = (tmp_path / "runs" / "demo" / "report" / "table.csv").read_text()
    assert shown.card["display"] in report and other.card["display"] not in report
