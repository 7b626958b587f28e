"""A run directory records its map; a run written before the default changed keeps the built-in towns."""

from __future__ import annotations

import yaml
from click.testing import CliRunner

from cli.evaluation import make_eval_env
from cli.main import cli
from cli.protocol import RunConfig, make_training_env
from cli.rundir import ENV_DEFAULTS_BEFORE, RunDir


def _train_follower(out, *sets):
    args = ["train", "--algo", "follower", "--out", str(out)]
    for s in sets:
        args += ["--set", s]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output
    return yaml.safe_load((out / "config.yaml").read_text())


def _town_of(env, town="Town04"):
    env.reset(seed=0, options={"town": town, "route": "R1"})
    name = env.unwrapped.town.name
    env.close()
    return name


def test_new_runs_write_every_changed_key(tmp_path):
    cfg = _train_follower(tmp_path / "real")
    assert {k: cfg["env"][k] for k in ENV_DEFAULTS_BEFORE} == {"map": "carla", "state_units": "scaled"}
    cfg = _train_follower(tmp_path / "builtin", "env.map=builtin")
    assert cfg["env"]["map"] == "builtin"
    assert _town_of(make_eval_env(RunDir(tmp_path / "builtin").read_config())) == "Town04"


def test_a_run_written_before_the_change_keeps_the_builtin_towns(tmp_path):
    """An old-style ``config.yaml`` (no ``env.map``) evaluates and resumes on the built-in towns."""
    out = tmp_path / "old"
    cfg = _train_follower(out)
    assert _town_of(make_eval_env(RunDir(out).read_config())) == "CarlaTown04"
    del cfg["env"]["map"]  # what a run trained before the change wrote
    (out / "config.yaml").write_text(yaml.safe_dump(cfg))
    read = RunDir(out).read_config()
    assert read["env"]["map"] == "builtin"
    assert {k: v for k, v in read["env"].items() if k != "map"} == cfg["env"]
    assert _town_of(make_eval_env(read)) == "Town04"  # eval and video build their env from it
    venv = make_training_env(RunConfig.from_dict(read))  # resume builds its training env from it too
    try:
        assert {e.unwrapped.town.name for e in venv.envs} <= {"Town05", "Town06"}
    finally:
        venv.close()
    res = CliRunner().invoke(cli, ["eval", str(out), "--episodes", "1", "--no-progress"])
    assert res.exit_code == 0, res.output
    assert yaml.safe_load((out / "config.yaml").read_text()) == cfg  # the file is left as written


def test_a_state_run_written_before_the_scaling_keeps_the_raw_state(tmp_path):
    """An old ``config.yaml`` (no ``env.state_units``) evaluates on the raw state its model was trained on."""
    out = tmp_path / "old_state"
    cfg = _train_follower(out, "env.observation=state")
    assert cfg["env"]["state_units"] == "scaled"
    del cfg["env"]["state_units"]
    (out / "config.yaml").write_text(yaml.safe_dump(cfg))
    read = RunDir(out).read_config()
    assert read["env"]["state_units"] == "raw"
    env = make_eval_env(read)
    try:
        obs, _ = env.reset(seed=0, options={"town": "Town03", "route": "R0"})
        assert env.unwrapped.config.state_units == "raw" and obs[23] > 20.0  # goal distance in metres
    finally:
        env.close()


def test_a_runs_action_repeat_holds_in_training_and_held_out_evaluation(tmp_path):
    out = tmp_path / "repeat"
    cfg = _train_follower(out, "env.action_repeat=4")
    assert cfg["env"]["action_repeat"] == 4
    read = RunDir(out).read_config()
    venv = make_training_env(RunConfig.from_dict(read))
    try:
        assert {e.unwrapped.config.action_repeat for e in venv.envs} == {4}
    finally:
        venv.close()
    env = make_eval_env(read)
    env.reset(seed=0, options={"town": "Town04", "route": "R1"})
    *_, info = env.step(env.action_space.sample())
    env.close()
    assert info["step"] == 4  # one decision of the agent, four control steps of the held-out town
