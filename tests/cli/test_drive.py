"""Keyboard mapping onto the 147 actions, and a headless drive/render-map run."""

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
    res = CliRunner().invoke(cli, ["render-map", "--towns", "Town05", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "Town05.png").stat().st_size > 10_000
