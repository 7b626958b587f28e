"""Keyboard mapping onto the 147 actions, and headless drive, render-map, list and video runs."""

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
