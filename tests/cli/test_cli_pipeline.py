"""train -> eval -> report through click's test runner, on two algorithms and two seeds.

Tiny runs (the ``debug`` budgets): the numbers are checked for consistency between files, not
for learning.
"""

import csv
import json

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from cli import environment, protocol
from cli.main import cli
from cli.protocol import is_better
from cli.rundir import ENV_DEFAULTS_BEFORE, RunDir
from town_gym.task import termination

ALGOS = ("ppo", "a2c")
SEEDS = (2, 3)
EPISODES = 3


def _ok(res):
    assert res.exit_code == 0, f"{res.output}\n{res.exception!r}"
    return res


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    runner = CliRunner()
    for algo in ALGOS:
        for seed in SEEDS:
            out = root / algo / f"seed_{seed}"
            _ok(
                runner.invoke(
                    cli,
                    [
                        "train",
                        "--algo",
                        algo,
                        "--seed",
                        str(seed),
                        "--budget",
                        "debug",
                        "--out",
                        str(out),
                        "--no-progress",
                    ],
                )
            )
            _ok(runner.invoke(cli, ["eval", str(out), "--episodes", str(EPISODES), "--no-progress"]))
    return root


def test_run_directory_files(runs):
    rd = RunDir(runs / "ppo" / "seed_2")
    cfg = yaml.safe_load(rd.config.read_text())
    assert cfg["algo"] == "ppo" and cfg["seed"] == 2 and cfg["budget"] == "debug"
    assert cfg["env_id"] == "TownGym/SourceTowns-v0" and cfg["steps"] == 256 and cfg["eval_every"] == 128
    assert cfg["algo_kwargs"]["n_steps"] == 64
    assert (rd.logs / "progress.csv").is_file()
    assert any(p.name.startswith("events.out.tfevents") for p in rd.logs.iterdir())
    rows = list(csv.DictReader(open(rd.selection_csv)))
    assert [int(r["step"]) for r in rows] == [128, 256]
    assert all(int(r["episodes"]) == 2 for r in rows)
    # how the validation episodes ended, counted per mode: the counts add up to the episodes
    modes = {"goal", "timeout", *termination.MODES}
    for r in rows:
        counts = {m: int(n) for m, n in (part.rsplit(" ", 1) for part in r["terminations"].split(", "))}
        assert set(counts) <= modes and sum(counts.values()) == int(r["episodes"])
        assert counts.get("goal", 0) == int(r["successes"])
    best = [r for r in rows if r["best"] == "1"]
    assert len(best) == 1
    sel = json.loads(rd.selection_json.read_text())
    assert sel["final"] and sel["selected_step"] == int(best[0]["step"])
    # the rule: no other row beats the selected one
    b = {k: float(best[0][k]) for k in ("success_pct", "collisions_per_km")}
    for r in rows:
        assert not is_better({k: float(r[k]) for k in b}, b) or r is best[0]
    assert (rd.root / sel["checkpoint"]).is_file()
    assert rd.status() == "evaluated"
    assert not list(rd.root.rglob("*.tmp*")), "temporary files left behind"


def test_eval_records_and_aggregates(runs):
    lists = []
    for algo in ALGOS:
        for seed in SEEDS:
            rd = RunDir(runs / algo / f"seed_{seed}")
            eps = list(csv.DictReader(open(rd.episodes_csv)))
            assert len(eps) == 2 * EPISODES
            assert {e["town"] for e in eps} == {"Town03", "Town04"}
            aggs = json.loads(rd.aggregates_json.read_text())
            for town, a in aggs.items():
                te = [e for e in eps if e["town"] == town]
                dist = sum(float(e["distance_m"]) for e in te)
                assert a["episodes"] == EPISODES
                assert a["successes"] == sum(int(e["success"]) for e in te)
                assert a["distance_km"] == pytest.approx(dist / 1000)
                col = sum(int(e["collisions"]) for e in te)
                inv = sum(int(e["lane_invasions"]) for e in te)
                if dist > 0:
                    assert a["collisions_per_km"] == pytest.approx(col / (dist / 1000))
                    assert a["lane_invasions_per_100m"] == pytest.approx(inv / (dist / 100))
                assert a["mean_speed_kmh"] == pytest.approx(np.mean([float(e["mean_speed_kmh"]) for e in te]))
            lists.append([(e["town"], e["route"], e["env_seed"]) for e in eps])
    # every run faces the same held-out episode list (fixed evaluation seed)
    assert all(lst == lists[0] for lst in lists)


def test_report_from_files(runs, tmp_path):
    res = _ok(CliRunner().invoke(cli, ["report", str(runs), "--baseline", "a2c", "--out", str(tmp_path)]))
    assert "report.md" in res.output
    md = (tmp_path / "report.md").read_text()
    assert (
        "Evaluation setting: actions sampled from the policy (seeded); start noise +-0.3 m lateral, "
        f"+-2 m longitudinal, +-0.1 rad heading; {EPISODES} episodes per town; evaluation seed 20260." in md
    )
    table = list(csv.DictReader(open(tmp_path / "table.csv")))
    assert {(r["town"], r["algo"]) for r in table} == {(t, a) for t in ("Town03", "Town04") for a in ALGOS}
    for r in table:
        vals = [
            json.loads((runs / r["algo"] / f"seed_{s}" / "eval" / "aggregates.json").read_text())[r["town"]]
            for s in SEEDS
        ]
        assert int(r["n_seeds"]) == 2
        assert float(r["success_pct_mean"]) == pytest.approx(np.mean([v["success_pct"] for v in vals]))
        assert float(r["distance_km_std"]) == pytest.approx(np.std([v["distance_km"] for v in vals], ddof=1))
    paired = list(csv.DictReader(open(tmp_path / "paired.csv")))
    assert {(p["town"], p["algo"], p["baseline"]) for p in paired} == {
        ("Town03", "ppo", "a2c"),
        ("Town04", "ppo", "a2c"),
    }
    assert all(int(p["n"]) == 2 and int(p["df"]) == 1 for p in paired)
    routes = list(csv.DictReader(open(tmp_path / "per_route.csv")))
    assert sum(int(r["episodes"]) for r in routes) == len(ALGOS) * len(SEEDS) * 2 * EPISODES
    assert (tmp_path / "success.png").stat().st_size > 1000


def test_sweep_skips_finished_and_resumes_broken(runs):
    # a "broken" run: budget raised after the process died at its last checkpoint (step 256)
    rd = RunDir(runs / "ppo" / "seed_3")
    cfg = yaml.safe_load(rd.config.read_text())
    cfg["steps"] = 384
    rd.config.write_text(yaml.safe_dump(cfg, sort_keys=False))
    rd.set_status("training")
    res = _ok(
        CliRunner().invoke(
            cli,
            [
                "sweep",
                "--algos",
                "ppo",
                "--seeds",
                "2,3",
                "--budget",
                "debug",
                "--episodes",
                str(EPISODES),
                "--out",
                str(runs),
            ],
        )
    )
    assert "ppo seed 2: done, skipped" in res.output
    assert "ppo seed 3: resumed and evaluated" in res.output
    rows = list(csv.DictReader(open(rd.selection_csv)))
    assert [int(r["step"]) for r in rows] == [128, 256, 384]
    assert rd.status() == "evaluated"


def test_follower_upper_bound(tmp_path):
    out = tmp_path / "follower"
    _ok(CliRunner().invoke(cli, ["train", "--algo", "follower", "--out", str(out)]))
    _ok(CliRunner().invoke(cli, ["eval", str(out), "--episodes", "2", "--no-progress"]))
    aggs = json.loads((out / "eval" / "aggregates.json").read_text())
    assert all(a["success_pct"] == 100.0 and a["collisions"] == 0 for a in aggs.values())


def test_dreamer_variant_through_the_cli(tmp_path):
    out = tmp_path / "dreamer_std" / "seed_2"
    _ok(
        CliRunner().invoke(
            cli, ["train", "--algo", "dreamer_std", "--budget", "debug", "--out", str(out), "--no-progress"]
        )
    )
    cfg = yaml.safe_load((out / "config.yaml").read_text())
    assert cfg["policy"] == "CnnPolicy" and cfg["ac_input"] == "f_t" and cfg["env"]["observation"] == "camera"
    _ok(CliRunner().invoke(cli, ["eval", str(out), "--towns", "Town04", "--episodes", "1", "--no-progress"]))
    aggs = json.loads((out / "eval" / "aggregates.json").read_text())
    assert list(aggs) == ["Town04"] and aggs["Town04"]["episodes"] == 1


def test_training_on_one_source_town_still_validates_on_both(tmp_path):
    out = tmp_path / "ppo"
    res = _ok(
        CliRunner().invoke(
            cli,
            [
                "train",
                "--algo",
                "ppo",
                "--budget",
                "debug",
                "--set",
                "env.towns=[Town05]",
                "--set",
                "val_episodes=4",
                "--out",
                str(out),
                "--no-progress",
            ],
        )
    )
    assert "4 source-town episodes" in res.output
    rows = list(csv.DictReader(open(out / "selection.csv")))
    assert [int(r["episodes"]) for r in rows] == [4, 4]
    progress = list(csv.DictReader(open(out / "logs" / "progress.csv")))
    assert any(r.get("val/success_pct") not in (None, "") for r in progress)


def test_video_of_selected_checkpoint(runs, tmp_path):
    res = _ok(
        CliRunner().invoke(
            cli,
            [
                "video",
                str(runs / "a2c" / "seed_2"),
                "--town",
                "Town03",
                "--route",
                "R1",
                "--out",
                str(tmp_path),
            ],
        )
    )
    mp4 = list(tmp_path.glob("*.mp4"))
    assert len(mp4) == 1 and mp4[0].stat().st_size > 1000 and "Town03" in mp4[0].name
    assert "wrote" in res.output


def test_sampled_eval_is_reproducible_and_deterministic_is_an_option(runs, tmp_path):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(runs / "a2c" / "seed_3", run)

    def evaluate(*flags):
        args = ["eval", str(run), "--towns", "Town03", "--episodes", "2", "--no-progress", *flags]
        res = _ok(CliRunner().invoke(cli, args))
        meta = json.loads((run / "eval" / "meta.json").read_text())
        return (run / "eval" / "episodes.csv").read_text(), meta, res.output

    first, meta, output = evaluate()
    assert evaluate()[0] == first  # the default (sampled) evaluation reproduces bit for bit
    assert meta["deterministic"] is False and meta["actions"] == "sampled"
    assert meta["start_noise"] == {"start_lateral_noise": 0.3, "start_longitudinal_noise": 2.0,
                                   "start_heading_noise": 0.1}
    assert "setting: actions sampled from the policy" in output
    _, meta, output = evaluate("--deterministic")
    assert meta["deterministic"] is True and meta["actions"] == "deterministic"
    assert "setting: policy mode (deterministic)" in output


@pytest.mark.parametrize("algo", ["dqn", "qrdqn", "recurrent_ppo", "sac", "td3"])
def test_other_baselines_train_and_evaluate(algo, tmp_path):
    out = tmp_path / algo
    _ok(
        CliRunner().invoke(
            cli, ["train", "--algo", algo, "--budget", "debug", "--out", str(out), "--no-progress"]
        )
    )
    _ok(CliRunner().invoke(cli, ["eval", str(out), "--towns", "Town03", "--episodes", "1", "--no-progress"]))
    assert json.loads((out / "eval" / "aggregates.json").read_text())["Town03"]["episodes"] == 1



def test_follower_run_keeps_its_env_settings_for_evaluation(tmp_path):
    def run(name, *sets):
        out = tmp_path / name
        args = ["train", "--algo", "follower", "--out", str(out)]
        for item in sets:
            args += ["--set", item]
        res = CliRunner().invoke(cli, args)
        assert res.exit_code == 0, res.output
        ev = ["eval", str(out), "--episodes", "4", "--towns", "Town03", "--no-progress"]
        res = CliRunner().invoke(cli, ev)
        assert res.exit_code == 0, res.output
        cfg = yaml.safe_load((out / "config.yaml").read_text())
        return cfg, list(csv.DictReader((out / "eval" / "episodes.csv").open()))

    cfg, noisy = run("noisy", "env.start_lateral_noise=0.5")
    recorded = {k: environment.env_default(k) for k in ENV_DEFAULTS_BEFORE}  # map, state_units
    assert cfg["env"] == {**protocol.START_NOISE, "start_lateral_noise": 0.5, **recorded}
    _, plain = run(
        "plain", "env.start_lateral_noise=0", "env.start_longitudinal_noise=0", "env.start_heading_noise=0"
    )
    assert [r["route"] for r in noisy] == [r["route"] for r in plain]  # the same fixed episode list
    assert all(r["success"] == "1" for r in noisy + plain)
    # the evaluation drove from the noisy starts: the episodes differ from the plain ones
    assert any(a["distance_m"] != b["distance_m"] for a, b in zip(noisy, plain, strict=True))
