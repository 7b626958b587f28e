"""Bad input exits non-zero with a one-line message and leaves nothing behind; held-out towns are refused."""

import gymnasium as gym
import pytest
from click.testing import CliRunner

from cli.environment import HeldOutTownError, assert_source_env
from cli.evaluation import EpisodeSpec, held_out_episodes
from cli.main import cli
from cli.protocol import SourceTownsOnly, check_source_only, make_run_config, validation_episodes


def _fails(args, *needles):
    res = CliRunner().invoke(cli, args)
    assert res.exit_code != 0, res.output
    assert res.exception is None or isinstance(res.exception, SystemExit), repr(res.exception)
    msg = res.output.strip().splitlines()[-1]
    for n in needles:
        assert n in msg, msg
    return msg


@pytest.mark.parametrize(
    "extra, needles",
    [
        (["--algo", "nope"], ("unknown algorithm 'nope'", "ppo", "follower")),
        (["--algo", "ppo", "--budget", "huge"], ("unknown budget 'huge'", "debug", "paper")),
        (["--algo", "ppo", "--set", "algo.n_stepz=3"], ("algo.n_stepz", "algo.n_steps")),
        (["--algo", "ppo", "--set", "env.observaton=state"], ("env.observaton", "env.observation")),
        (["--algo", "ppo", "--set", "bogus=1"], ("bogus", "steps")),
        (["--algo", "ppo", "--set", "noequals"], ("key=value",)),
        (["--algo", "ppo", "--set", "env.towns=[Town05,Town03]"], ("Town03", "held-out")),
        (["--algo", "ppo", "--set", "env.towns=Town09"], ("Town09",)),
        (["--algo", "ppo", "--steps", "0"], ("steps",)),
        (["--algo", "ppo", "--set", "env.start_lateral_noise=5"], ("start_lateral_noise", "0.7")),
        (["--algo", "follower", "--set", "algo.x=1"], ("only env.<key>", "env.start_heading_noise")),
        (["--algo", "follower", "--set", "env.start_heading_noise=2"], ("start_heading_noise",)),
        (["--algo", "follower", "--set", "env.towns=Town03"], ("Town03", "held-out")),
    ],
)
def test_train_bad_input(tmp_path, extra, needles):
    out = tmp_path / "run"
    _fails(["train", "--out", str(out), "--no-progress", *extra], *needles)
    assert not out.exists(), "a failed train left a run directory behind"


def test_train_failure_after_config_removes_run_dir(tmp_path):
    out = tmp_path / "run"
    # a value of the wrong type only fails when SB3 builds the model
    _fails(
        [
            "train",
            "--algo",
            "ppo",
            "--budget",
            "debug",
            "--set",
            "algo.n_steps=abc",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert not out.exists()


def test_eval_bad_input(tmp_path):
    _fails(["eval", str(tmp_path / "missing")], "not a run directory")
    out = tmp_path / "fol"
    assert CliRunner().invoke(cli, ["train", "--algo", "follower", "--out", str(out)]).exit_code == 0
    res = _fails(["eval", str(out), "--towns", "Town09"], "Town09", "Town03, Town04")
    assert "Town05" not in res and "Town06" not in res  # the choices are the held-out towns
    _fails(["eval", str(out), "--towns", "Town05"], "source town")
    _fails(["eval", str(out), "--episodes", "0"], "--episodes")


def test_drive_and_sweep_bad_input():
    _fails(["drive", "--town", "Town09"], "Town09", "Town03")
    _fails(["drive", "--town", "Town03", "--route", "R9"], "R9", "R0")
    _fails(["sweep", "--algos", "ppo,nope", "--seeds", "2"], "nope")
    _fails(["sweep", "--algos", "ppo", "--seeds", "a,b"], "--seeds")


def test_one_held_out_error_class_for_cli_env_and_town_losses():
    """One ``except HeldOutTownError`` catches the CLI's checks and the town-label check alike."""
    from dreamer_plugin.auxiliary import domain_label_from_info
    from town_gym import towns

    with pytest.raises(towns.HeldOutTownError):
        assert_source_env("TownGym/Town03-v0")
    with pytest.raises(towns.HeldOutTownError):
        domain_label_from_info({"town": "Town04", "domain_label": -1})
    assert HeldOutTownError is towns.HeldOutTownError


def test_held_out_enforcement():
    specs = validation_episodes(20)
    assert len(specs) == 20 and {s.town for s in specs} == {"Town05", "Town06"}
    assert validation_episodes(20) == specs  # fixed list
    with pytest.raises(HeldOutTownError):
        check_source_only([*specs, EpisodeSpec("Town03", "R0", 0)])
    with pytest.raises(HeldOutTownError):
        assert_source_env("TownGym/HeldOutTowns-v0")
    with pytest.raises(HeldOutTownError):
        make_run_config("ppo", 2, "debug", sets=["env.towns=Town04"])
    import town_gym  # noqa: F401

    env = SourceTownsOnly(gym.make("TownGym/HeldOutTowns-v0"))
    with pytest.raises(HeldOutTownError):
        env.reset(seed=0)
    with pytest.raises(HeldOutTownError):
        env.reset(seed=0, options={"town": "Town04", "route": "R0"})
    with pytest.raises(ValueError):
        held_out_episodes("Town05", 3)
    eps = held_out_episodes("Town03", 60)
    assert held_out_episodes("Town03", 60) == eps and {e.route for e in eps} <= {f"R{i}" for i in range(6)}


def test_list_shows_everything():
    res = CliRunner().invoke(cli, ["list"])
    assert res.exit_code == 0, res.output
    for needle in (
        "ppo",
        "recurrent_ppo",
        "qrdqn",
        "follower",
        "TownGym/SourceTowns-v0",
        "Town03 (held-out)",
        "Town05 (source)",
        "R5",
        "debug",
    ):
        assert needle in res.output
    lines = {line.split()[0]: line for line in res.output.splitlines() if line.startswith("  ")}
    assert "input=other" not in res.output
    assert "input: camera (state: cpu, debug)" in lines["ppo"]
    assert "input: camera (state: cpu, debug); continuous actions" in lines["sac"]
    assert "input: camera (state: cpu_state), actor-critic on f_t" in lines["dreamer_std"]


@pytest.mark.parametrize(
    "cmd", ["train", "eval", "sweep", "report", "list", "drive", "render-map", "video", "demo"]
)
def test_help_has_examples(cmd):
    res = CliRunner().invoke(cli, [cmd, "--help"])
    assert res.exit_code == 0 and "Example" in res.output


def test_eval_missing_checkpoint_and_unfinished_run(tmp_path):
    import json

    out = tmp_path / "ppo"
    assert (
        CliRunner()
        .invoke(cli, ["train", "--algo", "ppo", "--budget", "debug", "--out", str(out), "--no-progress"])
        .exit_code
        == 0
    )
    sel = json.loads((out / "selection.json").read_text())
    (out / sel["checkpoint"]).unlink()
    _fails(["eval", str(out), "--episodes", "1", "--no-progress"], "checkpoint", "missing")
    (out / "status.json").write_text('{"status": "training"}')
    _fails(["eval", str(out), "--episodes", "1"], "not finished training", "--resume")
    _fails(
        ["train", "--algo", "ppo", "--budget", "debug", "--out", str(out)], "already holds a run", "--resume"
    )
