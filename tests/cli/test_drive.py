"""Keyboard mapping onto the 147 actions, and headless drive, render-map, list and video runs."""

import pytest
from click.testing import CliRunner

from cli.drive import key_action
from cli.main import cli
from town_gym.vehicle.actions import index_to_control


def test_keys_map_onto_the_action_table():
    assert index_to_control(key_action(False, False, False, False, 0)) == (0.0, 0.0, 0.0)
    assert index_to_control(key_action(True, False, False, False, 0)) == (0.0, 1.0, 0.0)
    assert index_to_control(key_action(True, True, False, False, 0)) == (0.0, 0.0, 1.0)  # brake wins
    assert index_to_control(key_action(False, False, True, False, 0))[0] == 0.1  # positive steers left
    assert index_to_control(key_action(False, False, True, False, 5))[0] == 0.25
    assert index_to_control(key_action(False, False, False, True, 50))[0] == -0.5
    assert index_to_control(key_action(False, False, True, True, 50))[0] == 0.0


def test_drive_headless_and_render_map(tmp_path, monkeypatch):
    # SDL's dummy video driver, set by the test (town_gym never sets it): no window opens
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    res = CliRunner().invoke(
        cli, ["drive", "--town", "Town05", "--route", "R0", "--max-steps", "10", "--fps", "1000"]
    )
    assert res.exit_code == 0, res.output
    res = CliRunner().invoke(
        cli, ["render-map", "--towns", "Town05", "--out", str(tmp_path), "--map", "builtin"]
    )
    assert res.exit_code == 0, res.output
    assert (tmp_path / "Town05.png").stat().st_size > 10_000


def test_tools_work_on_the_real_towns(tmp_path, monkeypatch):
    """render-map, drive, list and video take CARLA's towns, by the map (the default) or by name."""
    import yaml

    from town_gym.towns import get_town

    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    res = CliRunner().invoke(cli, ["render-map", "--towns", "Town05,CarlaTown01", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in tmp_path.glob("*.png")) == ["CarlaTown01.png", "CarlaTown05.png"]
    assert min(p.stat().st_size for p in tmp_path.glob("*.png")) > 10_000
    res = CliRunner().invoke(cli, ["render-map", "--towns", "CarlaTown09", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "unknown town 'CarlaTown09'" in res.output
    for town in ("CarlaTown01", "Town04"):
        args = ["drive", "--town", town, "--route", "R1", "--max-steps", "5", "--fps", "1000"]
        res = CliRunner().invoke(cli, args)
        assert res.exit_code == 0, res.output
    res = CliRunner().invoke(cli, ["list", "--routes"])
    assert res.exit_code == 0, res.output
    assert "map carla" in res.output and "CarlaTown07" in res.output
    for town, name in (("Town05", "CarlaTown05"), ("CarlaTown02", "CarlaTown02")):
        r = get_town(name).routes["R2"]
        assert f"R2: {r.length:6.1f} m  {', '.join(r.tags)}" in res.output, town
    run = tmp_path / "follower"
    res = CliRunner().invoke(cli, ["train", "--algo", "follower", "--out", str(run)])
    assert res.exit_code == 0, res.output
    assert yaml.safe_load((run / "config.yaml").read_text())["env"]["map"] == "carla"
    args = ["video", str(run), "--town", "Town03", "--route", "R0", "--out", str(tmp_path / "v")]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output
    (mp4,) = (tmp_path / "v").glob("*.mp4")
    assert mp4.stat().st_size > 1000 and "Town03" in mp4.name


def test_follower_video_names_progress_and_eval_line(tmp_path):
    pytest.importorskip("moviepy")
    from cli.drive import record_video
    from cli.rundir import RunDir

    run = tmp_path / "follower" / "seed_0"  # trained with the default --seed 2, as the docs' example
    assert CliRunner().invoke(cli, ["train", "--algo", "follower", "--out", str(run)]).exit_code == 0
    frames = []
    paths = record_video(RunDir(run), "Town03", "R0", 1, tmp_path / "videos",
                         progress=lambda ep, n, frame: frames.append((ep, n, frame)))
    assert [p.name for p in paths] == ["follower_Town03-episode-0.mp4"]  # no seed, no training step
    assert frames[0] == (0, 1, 1) and [f[2] for f in frames] == list(range(1, len(frames) + 1))
    assert len(frames) > 50  # one call per frame: the bar moves through the episode
    res = CliRunner().invoke(cli, ["eval", str(run), "--towns", "Town03", "--episodes", "1", "--no-progress"])
    assert res.exit_code == 0, res.output
    assert "the privileged route follower's actions" in res.output
    assert "sampled from the policy" not in res.output


@pytest.mark.slow
def test_video_command_shows_a_progress_bar(tmp_path):
    pytest.importorskip("moviepy")
    run = tmp_path / "follower" / "seed_0"
    assert CliRunner().invoke(cli, ["train", "--algo", "follower", "--out", str(run)]).exit_code == 0
    res = CliRunner().invoke(cli, ["video", str(run), "--town", "Town03", "--route", "R0", "--out",
                                   str(tmp_path / "v")])
    assert res.exit_code == 0, res.output
    assert "video: episode 1/1" in res.output and "frame" in res.output  # tqdm's bar (stderr)
    assert "wrote" in res.output
