"""examples/plot_driving_check.py: the summary's best step is the run's selected checkpoint."""

import csv
import shutil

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
