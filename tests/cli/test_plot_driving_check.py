"""examples/plot_driving_check.py: the summary's best step is the selected checkpoint; the actor panel."""

import csv
import shutil

import numpy as np
import pytest

from cli import zoo


def test_the_summary_names_the_selected_checkpoint_not_the_first_best(load_example, tmp_path):
    # zoo:ppo_camera_carla's selection: 75 % first at 1,660,928 (one collision), selected at
    # 1,740,800 (75 %, none): the tie goes to fewer collisions, as `town-gym train` selects
    run = tmp_path / "ppo_cam"
    shutil.copytree(zoo.get("zoo:ppo_camera_carla").folder, run)
    out = tmp_path / "summary.csv"
    mod = load_example("plot_driving_check")
    assert mod.main([str(run), "--png", str(tmp_path / "c.png"), "--summary-csv", str(out)]) == 0
    (row,) = list(csv.DictReader(out.open()))
    assert (row["best_step"], row["best_success_pct"]) == ("1740800", "75.0")


def _progress(path, rows):
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["time/total_timesteps", "train/n_updates", "train/actor_entropy"])
        w.writeheader()
        w.writerows(rows)


def test_the_actor_panel_joins_a_resumed_runs_logs_and_refuses_a_run_without_them(load_example, tmp_path):
    run = tmp_path / "ppo_cam"
    shutil.copytree(zoo.get("zoo:ppo_camera_carla").folder, run)
    mod = load_example("plot_driving_check")
    args = [str(run), "--png", str(tmp_path / "c.png"), "--actor", str(tmp_path / "actor.png")]
    with pytest.raises(SystemExit, match="--actor: none of the runs logged train/actor_entropy"):
        mod.main(args)  # a PPO run logs no actor entropy of this kind
    _progress(run / "logs" / "progress.csv",
              [{"time/total_timesteps": 100 * i, "train/n_updates": 10 * i,
                "train/actor_entropy": 4.9 - i / 10} for i in range(1, 6)])
    _progress(run / "logs" / "resume_300" / "progress.csv",
              [{"time/total_timesteps": 100 * i, "train/n_updates": 10 * i, "train/actor_entropy": 1.0}
               for i in range(3, 8)])
    assert mod.main(args) == 0
    assert (tmp_path / "actor.png").stat().st_size > 10_000
    # the resumed process repeats the steps after its checkpoint: its rows replace the first log's
    s = mod.actor_entropy_series(run)
    assert s["steps"].tolist() == [100, 200, 300, 400, 500, 600, 700]
    assert s["entropy"].tolist() == pytest.approx([4.8, 4.7, 1.0, 1.0, 1.0, 1.0, 1.0])


def test_the_actor_panel_draws_the_state_information_where_a_run_logs_it(load_example, tmp_path):
    run = tmp_path / "cam"
    shutil.copytree(zoo.get("zoo:ppo_camera_carla").folder, run)
    mod = load_example("plot_driving_check")
    _progress(run / "logs" / "progress.csv",
              [{"time/total_timesteps": 100 * i, "train/n_updates": 10 * i, "train/actor_entropy": 2.0}
               for i in range(1, 4)])
    assert np.isnan(mod.actor_entropy_series(run)["state_info"]).all()  # logged before the metric existed
    path = run / "logs" / "resume_300" / "progress.csv"
    path.parent.mkdir(parents=True)
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["time/total_timesteps", "train/n_updates", "train/actor_entropy",
                                           "train/actor_state_info"])
        w.writeheader()
        w.writerows([{"time/total_timesteps": 100 * i, "train/n_updates": 10 * i, "train/actor_entropy": 1.0,
                      "train/actor_state_info": 0.01 * i} for i in range(3, 6)])
    s = mod.actor_entropy_series(run)
    assert s["state_info"][2:].tolist() == pytest.approx([0.03, 0.04, 0.05])
    out = tmp_path / "actor.png"
    assert mod.main([str(run), "--png", str(tmp_path / "c.png"), "--actor", str(out)]) == 0
    assert out.stat().st_size > 10_000
