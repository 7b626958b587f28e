"""`town-gym train --set env.route_commands=true`: route-conditioned agents on the camera, end to end.

With route commands the camera observation is ``Dict(camera=image, command=vector)``; the CLI
picks ``MultiInputPolicy`` and the run trains, validates, selects and evaluates as any other.
Tiny runs (the ``debug`` budgets, 40-step episodes): the files and the wiring are checked,
not learning.
"""

import csv
import json
import math

import gymnasium as gym
import numpy as np
import pytest
import torch
import yaml
from click.testing import CliRunner

import town_gym  # noqa: F401  (registers the ids)
from cli import registry
from cli.checks import ConfigError, check_sb3_image_size
from cli.evaluation import agent_view, check_observation_space
from cli.main import cli
from cli.rundir import RunDir
from town_gym.routes.commands import COMMAND_KEY, COMMANDS

COMMANDS_ON = ["--set", "env.route_commands=true", "--set", "env.max_steps=40"]
TINY = ["--budget", "debug", "--steps", "64", "--eval-every", "64", "--val-episodes", "1", "--no-progress"]


def _ok(res):
    assert res.exit_code == 0, f"{res.output}\n{res.exception!r}"
    return res


def _train(tmp_path, algo, *extra):
    out = tmp_path / algo
    args = ["train", "--algo", algo, "--out", str(out), *TINY, *COMMANDS_ON, *extra]
    res = _ok(CliRunner().invoke(cli, args))
    assert "policy MultiInputPolicy" in res.output
    cfg = yaml.safe_load((out / "config.yaml").read_text())
    assert cfg["policy"] == "MultiInputPolicy" and cfg["env"]["route_commands"] is True
    assert cfg["env"]["observation"] == "camera"
    return out, cfg


def _progress(out):
    return list(csv.DictReader(open(out / "logs" / "progress.csv")))


def _last_finite(rows, key):
    values = [float(r[key]) for r in rows if r.get(key) not in (None, "")]
    assert values and all(math.isfinite(v) for v in values), key
    return values[-1]


def _selected_model(out, algo):
    rd = RunDir(out)
    return registry.get_algorithm(algo).load().load(str(rd.root / rd.read_selection()["checkpoint"]))


def _eval_and_reject_observation_shift(out):
    _ok(CliRunner().invoke(cli, ["eval", str(out), "--towns", "Town03", "--episodes", "1", "--no-progress"]))
    aggs = json.loads((out / "eval" / "aggregates.json").read_text())
    assert aggs["Town03"]["episodes"] == 1
    # a held-out shift may not take the command away from a policy that reads it: one line, no files
    res = CliRunner().invoke(cli, ["eval", str(out), "--towns", "Town03", "--episodes", "1", "--no-progress",
                                   "--set", "env.route_commands=false"])
    assert res.exit_code == 2 and "Traceback" not in res.output
    line = next(ln for ln in res.output.splitlines() if ln.startswith("Error:"))
    assert "route_commands=false" in line and "command: 5 float32" in line and "trained on" in line
    assert not any(p.name.startswith("shift_") for p in (out / "eval").iterdir())


@pytest.mark.parametrize("algo", ["dreamer_std", "sem_adv_aux"])
def test_dreamer_trains_and_evaluates_on_camera_with_route_commands(tmp_path, algo):
    # OpenCLIP targets in batches of 8 frames: the 32 prefill frames have theirs by the first update
    out, _ = _train(tmp_path, algo, *(["--set", "algo.clip_batch_size=8"] if algo == "sem_adv_aux" else []))
    rows = _progress(out)
    assert max(int(r["train/n_updates"]) for r in rows if r.get("train/n_updates")) >= 1
    assert _last_finite(rows, "train/loss_dec") > 0.0
    if algo == "sem_adv_aux":  # the auxiliaries trained beside the command key
        assert _last_finite(rows, "train/aux/loss_sem") > 0.0
        assert _last_finite(rows, "train/aux/loss_adv") != 0.0
    model = _selected_model(out, algo)
    space = model.observation_space
    assert isinstance(space, gym.spaces.Dict) and set(space.spaces) == {"camera", COMMAND_KEY}
    assert model.policy.wm.layout.vector_keys == (COMMAND_KEY,)
    _eval_and_reject_observation_shift(out)


def test_ppo_multi_input_policy_reads_the_command(tmp_path):
    camera = ["env.observation=camera", "env.camera.width=64", "env.camera.height=64"]  # NatureCNN: >= 36 px
    out, cfg = _train(tmp_path, "ppo", *(a for item in camera for a in ("--set", item)))
    model = _selected_model(out, "ppo")
    assert set(model.policy.features_extractor.extractors) == {"camera", COMMAND_KEY}
    env = gym.make("TownGym/SourceTowns-v0", **cfg["env"])
    obs, _ = env.reset(seed=0)
    other = {**obs, COMMAND_KEY: obs[COMMAND_KEY].copy()}
    other[COMMAND_KEY][: len(COMMANDS)] = np.roll(other[COMMAND_KEY][: len(COMMANDS)], 1)  # another command
    with torch.no_grad():
        logits = [model.policy.get_distribution(model.policy.obs_to_tensor(o)[0]).distribution.logits
                  for o in (obs, other)]
    assert not torch.allclose(*logits)  # the action distribution depends on the command
    _eval_and_reject_observation_shift(out)


@pytest.mark.parametrize("observation", ["camera", "birdview"])
def test_an_image_too_small_for_sb3_is_one_line_before_any_file(tmp_path, observation):
    out = tmp_path / "ppo"
    prefix = "birdview_" if observation == "birdview" else ""
    args = ["train", "--algo", "ppo", "--out", str(out), *TINY, *COMMANDS_ON,
            "--set", f"env.observation={observation}", "--set", f"env.camera.{prefix}width=32"]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 2 and "Traceback" not in res.output, res.output
    line = next(ln for ln in res.output.splitlines() if ln.startswith("Error:"))
    assert f"'{observation}' observation is 32 x 128 px" in line and f"env.camera.{prefix}width" in line
    assert not out.exists()


def test_the_size_check_follows_natures_cnn_and_leaves_custom_extractors_alone():
    def image(side, first=False):
        return gym.spaces.Box(0, 255, (3, side, side) if first else (side, side, 3), np.uint8)

    check_sb3_image_size(image(36), "CnnPolicy", {})  # NatureCNN's smallest input: 1 x 1 after its convs
    check_sb3_image_size(gym.spaces.Dict(camera=image(36, first=True)), "MultiInputPolicy", {})
    with pytest.raises(ConfigError, match="'image' observation is 35 x 35 px"):
        check_sb3_image_size(image(35), "CnnPolicy", {})
    custom = {"policy_kwargs": {"features_extractor_class": object}}
    check_sb3_image_size(image(16), "CnnPolicy", custom)
    check_sb3_image_size(image(16), "MlpPolicy", {})


def test_the_observation_check_allows_the_transpose_only():
    cam = gym.spaces.Box(0, 255, (32, 32, 3), np.uint8)
    cmd = gym.spaces.Box(0.0, 1000.0, (5,), np.float32)
    trained = agent_view(gym.spaces.Dict(camera=cam, command=cmd))
    assert trained["camera"].shape == (3, 32, 32)
    check_observation_space(trained, gym.spaces.Dict(camera=cam, command=cmd))
    with pytest.raises(ConfigError, match=r"observes 32x32x3 uint8, but .* trained on \{camera: 3x32x32"):
        check_observation_space(trained, cam, {"route_commands": False})
