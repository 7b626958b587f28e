"""The report rebuilt from run-directory files alone, on seed-level inputs with known answers."""

import csv
import json
import math

import pytest
from click.testing import CliRunner

from cli.evaluation import EPISODE_FIELDS, aggregate
from cli.main import cli
from cli.rundir import RunDir, atomic_write_csv, atomic_write_json, atomic_write_yaml

T975_DF2 = 4.302652730


def _episode(town, route, success, dist, col=0, inv=0, term=None, speed=20.0):
    return {
        "town": town,
        "route": route,
        "success": int(success),
        "termination": term or ("goal" if success else "off_road"),
        "distance_m": dist,
        "collisions": col,
        "lane_invasions": inv,
        "off_center_m": 0.5,
        "heading_error_rad": 0.02,
        "mean_speed_kmh": speed,
        "steps": 100,
        "return": 1.0,
        "env_seed": 1,
    }


def _write_run(root, algo, seed, ac_input, per_town):
    rd = RunDir(root / algo / f"seed_{seed}")
    atomic_write_yaml(rd.config, {"algo": algo, "seed": seed, "display": algo.upper(), "ac_input": ac_input})
    rows, aggs = [], {}
    for town, eps in per_town.items():
        for i, e in enumerate(eps):
            rows.append({**e, "algo": algo, "seed": seed, "episode": i, "checkpoint_step": 10})
        aggs[town] = aggregate(eps)
    atomic_write_csv(rd.episodes_csv, rows, EPISODE_FIELDS)
    atomic_write_json(rd.aggregates_json, aggs)
    rd.set_status("evaluated")


@pytest.fixture()
def runs(tmp_path):
    # method "ours": successes 3, 4, 5 of 6 per seed; baseline: 1, 3, 2 of 6.
    for seed, k_ours, k_base in ((2, 3, 1), (3, 4, 3), (4, 5, 2)):
        ours = [_episode("Town03", f"R{i}", i < k_ours, 100.0, col=int(i == 5), inv=2) for i in range(6)]
        base = [
            _episode("Town03", f"R{i}", i < k_base, 50.0, inv=1, term="collision" if i == 5 else None)
            for i in range(6)
        ]
        _write_run(tmp_path, "ours", seed, "f_t", {"Town03": ours})
        _write_run(tmp_path, "base", seed, "s_t", {"Town03": base})
    return tmp_path


def test_report_numbers(runs, tmp_path):
    res = CliRunner().invoke(cli, ["report", str(runs), "--baseline", "base", "--out", str(tmp_path / "rep")])
    assert res.exit_code == 0, res.output
    rep = tmp_path / "rep"
    table = {r["algo"]: r for r in csv.DictReader(open(rep / "table.csv"))}
    # ours: success 50, 66.7, 83.3 %; distance 0.6 km per seed; collisions/km: 1 event... only when i==5 fails
    assert float(table["ours"]["success_pct_mean"]) == pytest.approx(100 * 4 / 6)
    assert float(table["ours"]["success_pct_std"]) == pytest.approx(100 / 6)
    assert float(table["ours"]["distance_km_mean"]) == pytest.approx(0.6)
    # collisions: 1 per seed over 0.6 km; lane invasions 12 per 600 m = 2 per 100 m
    assert float(table["ours"]["collisions_per_km_mean"]) == pytest.approx(1 / 0.6)
    assert float(table["ours"]["lane_invasions_per_100m_mean"]) == pytest.approx(2.0)
    assert float(table["base"]["lane_invasions_per_100m_mean"]) == pytest.approx(2.0)  # 6 per 300 m
    ci = {r["algo"]: r for r in csv.DictReader(open(rep / "success_ci.csv"))}
    half = T975_DF2 * (100 / 6) / math.sqrt(3)
    assert float(ci["ours"]["ci_high"]) == pytest.approx(100 * 4 / 6 + half)
    assert float(ci["ours"]["ci_high_clipped"]) == 100.0  # 66.7 + 41.4 clipped
    paired = list(csv.DictReader(open(rep / "paired.csv")))
    assert len(paired) == 1 and paired[0]["algo"] == "ours" and paired[0]["baseline"] == "base"
    # differences (3-1, 4-3, 5-2)/6 = 33.3, 16.7, 50 pp: mean 33.3, sd 16.7
    assert float(paired[0]["mean_diff_pp"]) == pytest.approx(100 / 3)
    assert float(paired[0]["t"]) == pytest.approx((100 / 3) / ((100 / 6) / math.sqrt(3)))
    assert int(paired[0]["df"]) == 2
    routes = {(r["algo"], r["route"]): r for r in csv.DictReader(open(rep / "per_route.csv"))}
    assert float(routes[("ours", "R0")]["success_pct"]) == 100.0
    assert float(routes[("ours", "R3")]["success_pct"]) == pytest.approx(200 / 3)
    assert int(routes[("ours", "R5")]["episodes"]) == 3
    fails = {(r["algo"], r["mode"]): r for r in csv.DictReader(open(rep / "failure_modes.csv"))}
    # base fails 5+3+4 = 12 episodes, 3 of them collisions (R5 of each seed)
    assert int(fails[("base", "collision")]["count"]) == 3
    assert float(fails[("base", "collision")]["share_pct"]) == pytest.approx(25.0)
    md = (rep / "report.md").read_text()
    assert "Town03" in md and "66.7 +- 16.7" in md
    for png in ("success.png", "failure_modes.png"):
        assert (rep / png).stat().st_size > 1000


def test_rates_are_totals_over_distance_not_means_of_ratios():
    eps = [_episode("Town03", "R0", True, 1000.0, col=1), _episode("Town03", "R1", False, 10.0, col=1)]
    agg = aggregate(eps)
    assert agg["collisions_per_km"] == pytest.approx(2 / 1.01)  # mean of ratios would be (1 + 100) / 2


def test_report_bad_inputs(runs, tmp_path):
    r = CliRunner().invoke(cli, ["report", str(runs), "--baseline", "nope"])
    assert r.exit_code != 0 and "nope" in r.output and "ours" in r.output
    r = CliRunner().invoke(cli, ["report", str(tmp_path / "missing")])
    assert r.exit_code != 0 and "does not exist" in r.output
    empty = tmp_path / "empty"
    empty.mkdir()
    r = CliRunner().invoke(cli, ["report", str(empty)])
    assert r.exit_code != 0 and "no evaluated run" in r.output
    json.dumps({})


def _write_meta(root, algo, seed, deterministic, lateral=0.3):
    noise = {"start_lateral_noise": lateral, "start_longitudinal_noise": 2.0, "start_heading_noise": 0.1}
    meta = {"eval_seed": 20260, "episodes_per_town": 6, "deterministic": deterministic, "start_noise": noise}
    atomic_write_json(RunDir(root / algo / f"seed_{seed}").eval_dir / "meta.json", meta)


def test_report_states_the_evaluation_setting(runs, tmp_path):
    for algo in ("ours", "base"):
        for seed in (2, 3, 4):
            _write_meta(runs, algo, seed, deterministic=False)
    res = CliRunner().invoke(cli, ["report", str(runs), "--out", str(tmp_path / "rep")])
    assert res.exit_code == 0, res.output
    md = (tmp_path / "rep" / "report.md").read_text()
    assert (
        "Evaluation setting: actions sampled from the policy (seeded); start noise +-0.3 m lateral, "
        "+-2 m longitudinal, +-0.1 rad heading; 6 episodes per town; evaluation seed 20260." in md
    )


def test_report_warns_when_runs_were_evaluated_differently(runs, tmp_path):
    for seed in (2, 3, 4):
        _write_meta(runs, "ours", seed, deterministic=False)
        _write_meta(runs, "base", seed, deterministic=True, lateral=0.0)
    (RunDir(runs / "base" / "seed_4").eval_dir / "meta.json").unlink()
    res = CliRunner().invoke(cli, ["report", str(runs), "--out", str(tmp_path / "rep")])
    assert res.exit_code == 0, res.output
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "Evaluation settings differ between runs; their numbers are not comparable" in md
    assert "- actions sampled from the policy (seeded); start noise +-0.3 m lateral" in md
    assert "- policy mode (deterministic); start noise +-0 m lateral, +-2 m longitudinal" in md
    assert "- not recorded (eval/meta.json missing" in md and md.count("base seed 4") == 1


def test_report_labels_each_run_with_its_observation(tmp_path):
    from cli.report import run_label

    ppo = {"algo": "ppo", "display": "PPO (SB3)", "env": {"observation": "state"}}
    assert run_label(ppo) == "PPO (SB3) [state]"
    assert run_label({"algo": "dreamer_std", "display": "Dreamer-Std", "env": {}}) == "Dreamer-Std [camera]"
    assert run_label({"algo": "follower", "display": "Route follower (privileged)", "env": {}}) == (
        "Route follower (privileged)"
    )
    eps = [_episode("Town03", f"R{i}", i < 3, 100.0) for i in range(6)]
    for algo, obs in (("ppo", "state"), ("dreamer_std", "camera")):
        for seed in (2, 3):
            _write_run(tmp_path / "runs", algo, seed, "other", {"Town03": eps})
            rd = RunDir(tmp_path / "runs" / algo / f"seed_{seed}")
            cfg = {"algo": algo, "seed": seed, "display": algo.upper(), "env": {"observation": obs}}
            atomic_write_yaml(rd.config, cfg)
    res = CliRunner().invoke(cli, ["report", str(tmp_path / "runs"), "--out", str(tmp_path / "rep")])
    assert res.exit_code == 0, res.output
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "PPO [state]" in md and "DREAMER_STD [camera]" in md
    methods = {r["method"] for r in csv.DictReader(open(tmp_path / "rep" / "success_ci.csv"))}
    assert methods == {"PPO [state]", "DREAMER_STD [camera]"}  # the CSVs behind the figures too
