"""Weights-only agent files: a Dreamer agent round-trips through safetensors exactly, no pickle involved;
damaged or foreign files fail in one line."""

import json

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces

import dreamer_plugin
from dreamer_plugin.variants import DreamerStd
from dreamer_plugin.weights import (
    WeightsError,
    read_record,
    read_tensors,
    sha256_of,
    space_from_dict,
    space_to_dict,
    write_tensors,
)


class _StateEnv(gym.Env):
    observation_space = spaces.Box(-np.inf, np.inf, (6,), np.float32)
    action_space = spaces.Discrete(147)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), 0.0, False, False, {}


@pytest.mark.parametrize(
    "space",
    [
        spaces.Box(-np.inf, np.inf, (6,), np.float32),
        spaces.Box(np.array([-1.0, 0.0], np.float32), np.array([1.0, np.inf], np.float32), (2,), np.float32),
        spaces.Box(0, 255, (3, 8, 8), np.uint8),
        spaces.Discrete(147),
        spaces.MultiDiscrete([3, 4]),
        spaces.Dict({"camera": spaces.Box(0, 255, (8, 8, 3), np.uint8), "command": spaces.Box(0, 1, (5,))}),
    ],
)
def test_spaces_round_trip_through_json(space):
    data = json.loads(json.dumps(space_to_dict(space)))  # strict JSON: infinities as text
    assert "Infinity" not in json.dumps(data)
    assert space_from_dict(data) == space


def test_a_dreamer_agent_round_trips_exactly(tmp_path):
    model = DreamerStd("MlpPolicy", _StateEnv(), size="debug", seed=0, device="cpu")
    path = dreamer_plugin.save_weights(model, tmp_path / "a.safetensors", {"note": "x"})
    assert path.read_bytes()[8:9] == b"{"  # a safetensors JSON header, not a pickle/zip
    back = dreamer_plugin.load(path, device="cpu", sha256=sha256_of(path))
    assert type(back) is DreamerStd and back.observation_space == model.observation_space
    mine, theirs = model.policy.state_dict(), back.policy.state_dict()
    assert mine.keys() == theirs.keys() and all(torch.equal(mine[k], theirs[k]) for k in mine)
    obs = np.stack([model.observation_space.sample() for _ in range(4)])
    assert np.array_equal(model.predict(obs, deterministic=True)[0], back.predict(obs, deterministic=True)[0])
    assert read_record(read_tensors(path)[1], path)["facts"] == {"note": "x"}
    assert not any(k.endswith("_opt") for k in read_tensors(path)[0])  # no optimiser state


def test_damaged_and_foreign_files_fail_in_one_line(tmp_path):
    model = DreamerStd("MlpPolicy", _StateEnv(), size="debug", seed=0, device="cpu")
    path = dreamer_plugin.save_weights(model, tmp_path / "a.safetensors")
    tensors, meta = read_tensors(path)
    record = read_record(meta, path)
    (tmp_path / "junk.safetensors").write_bytes(b"\x10\x00\x00\x00\x00\x00\x00\x00not json at all!")
    write_tensors(tmp_path / "plain.safetensors", tensors, None)
    write_tensors(
        tmp_path / "os.safetensors", tensors, {**record, "agent": {**record["agent"], "class": "system"}}
    )
    cases = [
        (path, "0" * 64, "sha256 .* differs"),
        (tmp_path / "junk.safetensors", None, "not a safetensors weights file"),
        (tmp_path / "missing.safetensors", None, "cannot read"),
        (tmp_path / "plain.safetensors", None, "not a town-gym weights file"),
        (tmp_path / "os.safetensors", None, "'system' is not a dreamer_plugin agent"),
        ("zoo:x", None, r"load a zoo agent with cli.zoo.load\('zoo:x'\)"),
    ]
    for p, sha, msg in cases:
        with pytest.raises(WeightsError, match=msg) as info:
            dreamer_plugin.load(p, device="cpu", sha256=sha)
        assert "\n" not in str(info.value) and str(p) in str(info.value)
