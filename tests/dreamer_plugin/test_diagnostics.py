"""The world-model diagnostics (dreamer_plugin.diagnostics): the arrays that examples/dreamer_diagnostics.py
draws, and the action probe that tells whether a model has learned what its actions do."""

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces

from dreamer_plugin import DreamerV3, diagnostics

TINY = dict(
    deter=32, hidden=32, units=32, stoch=4, classes=4, mlp_layers=1, head_layers=1, cnn_depth=4,
    batch_size=8, batch_length=8, imag_horizon=5, log_every=1000, model_lr=1e-3,
)


class PayForOne(gym.Env):
    """The observation shows the last action (a frame, or a vector); action 1 pays 1, action 0 pays 0."""

    action_space = spaces.Discrete(2)

    def __init__(self, image: bool):
        self.image = image
        self.observation_space = (
            spaces.Box(0, 255, (16, 16, 3), np.uint8) if image else spaces.Box(-1, 1, (2,), np.float32)
        )

    def _obs(self, a):
        if self.image:
            return np.full((16, 16, 3), 40 + 160 * a, np.uint8)
        return np.array([a, 1 - a], np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self._obs(0), {}

    def step(self, action):
        self.t += 1
        return self._obs(int(action)), float(action), False, self.t >= 20, {}


def _trained(policy: str, image: bool, updates: int) -> DreamerV3:
    """A tiny agent whose replay holds 400 uniformly random steps, after ``updates`` model updates."""
    m = DreamerV3(policy, PayForOne(image), seed=0, size="debug", prefill=400, train_ratio=0, **TINY)
    m.learn(400)
    for _ in range(updates):
        m.train_step()
    return m


def test_predictions_and_open_loop_have_the_batch_shapes():
    m = _trained("CnnPolicy", True, 30)
    batch = diagnostics.sample_batch(m, 4, 8)
    pred = diagnostics.predict_batch(m, batch)
    assert pred.frames.shape == pred.recon.shape == (4, 8, 16, 16, 3) and pred.recon.dtype == np.uint8
    assert pred.reward.shape == pred.reward_pred.shape == pred.cont.shape == (4, 8)
    assert set(np.unique(pred.frames)) <= {40, 200}  # the replayed frames themselves
    real, imag, r, r_pred = diagnostics.open_loop(m, batch, context=3)
    assert real.shape == imag.shape == pred.frames.shape and r.shape == r_pred.shape == (4, 8)
    with pytest.raises(ValueError, match="context must be in 1..7"):
        diagnostics.open_loop(m, batch, context=8)
    assert {"recon_mse", "mean_frame_mse", "reward_corr", "cont_brier"} <= set(diagnostics.summary(pred))


def test_the_action_probe_tells_a_paying_action_from_one_that_does_not():
    one_hot = {"zero": np.array([1.0, 0.0]), "one": np.array([0.0, 1.0])}
    untrained = _trained("MlpPolicy", False, 0)
    batch = diagnostics.sample_batch(untrained, 8, 8)
    before = diagnostics.action_probe(untrained, batch, one_hot, context=4, horizon=5)
    assert set(before) == {"zero", "one"}
    assert set(before["one"]) == {"reward_sum", "reward_sum_std", "cont", "value_end"}
    assert abs(before["one"]["reward_sum"] - before["zero"]["reward_sum"]) < 0.5  # zero-initialised head
    m = _trained("MlpPolicy", False, 300)
    batch = diagnostics.sample_batch(m, 8, 8)
    probe = diagnostics.action_probe(m, batch, one_hot, context=4, horizon=5)
    # holding action 1 for 5 steps pays 5 in the env, action 0 pays 0: the trained model knows it
    assert probe["one"]["reward_sum"] - probe["zero"]["reward_sum"] > 2.5, probe
    torch.manual_seed(5)
    again = diagnostics.action_probe(m, batch, one_hot, context=4, horizon=5)
    torch.manual_seed(5)
    assert again == diagnostics.action_probe(m, batch, one_hot, context=4, horizon=5)  # seeded: repeatable
    with pytest.raises(ValueError, match="context must be in 1..8"):
        diagnostics.action_probe(m, batch, one_hot, context=9)


class PayForOneAt(PayForOne):
    """PayForOne with the info keys of a town_gym step that the steering probe records."""

    def step(self, action):
        obs, r, term, trunc, _ = super().step(action)
        return obs, r, term, trunc, {"lateral_offset": 0.1 * self.t, "heading_error": 0.0}


def test_the_steer_probe_sets_imagined_against_real_sums_from_the_same_start():
    m = _trained("CnnPolicy", True, 250)
    rows = diagnostics.steer_probe(
        m, lambda: PayForOneAt(True), seeds=[0, 1, 2], warm_action=0, actions={"zero": 0, "one": 1},
        warm_steps=2, horizon=5,
    )
    assert [r["seed"] for r in rows] == [0, 1, 2]
    for r in rows:
        assert r["lateral_offset"] == pytest.approx(0.2)  # the info after the 2 warm-up steps
        # the env's sums: holding action 1 pays 5 over the 5 steps, action 0 pays nothing
        assert r["env/one"] == 5.0 and r["env/zero"] == 0.0
        # the model, trained on frames that show the last action, imagines the same order
        assert r["model/one"] - r["model/zero"] > 2.5, r


class FramesOnly(PayForOneAt):
    """An env that fails the probe if its rollouts are used for the real sums."""

    def step(self, action):
        obs, r, term, trunc, info = super().step(action)
        return obs, r - 100.0, term, trunc, info


def test_the_steer_probe_takes_its_real_sums_from_the_reward_env():
    m = _trained("CnnPolicy", True, 0)
    rows = diagnostics.steer_probe(
        m, lambda: FramesOnly(True), seeds=[0], warm_action=0, actions={"one": 1},
        warm_steps=2, horizon=3, make_reward_env=lambda: PayForOneAt(False),
    )
    assert rows[0]["env/one"] == 3.0  # not -297: FramesOnly only filtered the warm-up frames


def test_a_zoo_agent_runs_the_steer_probe_from_its_weights(load_example, tmp_path, monkeypatch):
    mod = load_example("dreamer_diagnostics")
    out = tmp_path / "probe"
    monkeypatch.setattr(
        "sys.argv",
        ["dreamer_diagnostics", "zoo:dreamer_std_state_carla", "--out", str(out),
         "--steer-probe", "2", "--steer-horizon", "3"],
    )
    mod.main()
    import json

    summ = json.loads((out / "summary.json").read_text())
    probe = summ["steer_probe"]
    assert summ["step"] == 65000 and probe["starts"] == 2 and probe["horizon"] == 3
    for r in probe["rows"]:  # both sums for each of the five steering actions
        assert {f"{src}/{name}" for src in ("model", "env") for name in mod.STEER_ACTIONS} <= set(r)


@pytest.mark.parametrize(
    "name, args, message",
    [
        # a zoo agent has no replay for the other diagnostics
        ("zoo:dreamer_std_state_carla", [], "give --steer-probe N"),
        ("zoo:ppo_state_carla", ["--steer-probe", "1"], "not a Dreamer agent"),  # no world model
    ],
)
def test_a_zoo_agent_without_a_probe_it_supports_is_one_error(
    load_example, tmp_path, monkeypatch, name, args, message
):
    mod = load_example("dreamer_diagnostics")
    monkeypatch.setattr("sys.argv", ["dreamer_diagnostics", name, "--out", str(tmp_path / "o"), *args])
    with pytest.raises(SystemExit, match=message):
        mod.main()
    assert not (tmp_path / "o").exists()  # nothing half-written


class Position(gym.Env):
    """A car on a line: action 1 moves it one step left, 0 one step right; the frame's brightness
    shows where it is, and ``heading_error`` is noise that no frame shows."""

    action_space = spaces.Discrete(2)
    observation_space = spaces.Box(0, 255, (16, 16, 3), np.uint8)

    def _obs(self):
        return np.full((16, 16, 3), 40 + 20 * self.x, np.uint8)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t, self.x = 0, int(self.np_random.integers(0, 9))
        return self._obs(), {}

    def step(self, action):
        self.t += 1
        self.x = int(np.clip(self.x + (1 if int(action) == 1 else -1), 0, 8))
        info = {"lateral_offset": self.x - 4.0, "heading_error": float(self.np_random.normal())}
        return self._obs(), 0.0, False, self.t >= 20, info


def test_the_latent_probe_reads_what_the_frames_show_and_what_the_prior_predicts():
    def probe(m):
        return diagnostics.latent_probe(
            m, Position, seeds=list(range(16)), max_steps=20, explore=0.5, hold=3, horizons=(1, 3),
            quantities=("lateral_offset", "heading_error"), max_offset=None,
        )

    untrained = DreamerV3("CnnPolicy", Position(), seed=0, size="debug", prefill=400, train_ratio=0, **TINY)
    untrained.learn(400)
    trained = DreamerV3("CnnPolicy", Position(), seed=0, size="debug", prefill=400, train_ratio=0, **TINY)
    trained.learn(400)
    for _ in range(300):
        trained.train_step()
    before, after = probe(untrained), probe(trained)
    assert after["samples"]["train"] == after["samples"]["test"] == 8 * 19  # every frame but the first
    assert after["posterior"]["lateral_offset"] > 0.9 and after["embed"]["lateral_offset"] > 0.9, after
    assert after["posterior"]["heading_error"] < 0.2, after  # noise no frame shows reads out as nothing
    # where the car will be three steps on, under the logged actions, is the trained prior's
    assert after["open_loop"]["3"]["lateral_offset"] > 0.8, after
    gain = after["open_loop"]["3"]["lateral_offset"] - before["open_loop"]["3"]["lateral_offset"]
    assert gain > 0.3, before


def test_the_feature_probe_reads_a_shipped_camera_agent(load_example, monkeypatch, capsys):
    mod = load_example("feature_probe")
    argv = ["feature_probe", "zoo:ppo_camera_carla", "--episodes", "4", "--max-steps", "8"]
    monkeypatch.setattr("sys.argv", argv)
    mod.main()
    import json

    out = json.loads(capsys.readouterr().out)
    assert set(out["features"]) == set(diagnostics.LATENT_QUANTITIES)
    # the frames it read: the policy's 512 CNN features, each within MAX_OFFSET of the path
    torch.manual_seed(0)  # as main: the same sampled actions, so the same frames
    entry = mod.zoo.get("zoo:ppo_camera_carla")
    model = mod.zoo.load("zoo:ppo_camera_carla", device="cpu")
    env_kwargs = {**entry.env_settings(), **mod.PROBE_START_NOISE}
    eps = mod.drive(model, env_kwargs, 4, 8, explore=0.1, hold=5)
    assert out["samples"] == {"train": len(eps[0]) + len(eps[2]), "test": len(eps[1]) + len(eps[3])}
    rows = [r for e in eps for r in e]
    assert all(f.shape == (512,) and abs(q[0]) <= diagnostics.MAX_OFFSET for f, q in rows)


def test_the_feature_probe_refuses_a_dreamer_agent(load_example, monkeypatch):
    mod = load_example("feature_probe")
    monkeypatch.setattr("sys.argv", ["feature_probe", "zoo:dreamer_std_state_carla"])
    with pytest.raises(SystemExit, match="not an SB3 actor-critic agent.*--latent-probe"):
        mod.main()


def test_the_linear_readout_recovers_a_linear_quantity_and_not_noise():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(400, 20))
    y = np.stack([x[:, 0] * 2.0 - x[:, 3], rng.normal(size=400)], 1)
    x[:200, 5] = 0.0  # an input the fitted rows barely use (a ReLU unit, a latent class) ...
    x[0, 5] = 0.01
    read = diagnostics.linear_readout(x[:200], y[:200])
    score = diagnostics.r2(y[200:], read(x[200:]))
    assert score[0] > 0.95 and score[1] < 0.1  # ... whose later values do not blow it up


def test_a_latent_probe_with_too_few_frames_is_one_error(load_example, tmp_path, monkeypatch):
    mod = load_example("dreamer_diagnostics")
    out = tmp_path / "probe"
    argv = ["dreamer_diagnostics", "zoo:dreamer_std_state_carla", "--out", str(out),
            "--latent-probe", "2", "--latent-steps", "3"]
    monkeypatch.setattr("sys.argv", argv)
    with pytest.raises(SystemExit, match="--latent-probe 2: latent_probe: .* give more seeds or max_steps"):
        mod.main()
    assert not out.exists()


def test_actor_choice_is_zero_for_an_actor_that_ignores_its_state():
    m = _trained("MlpPolicy", False, 5)
    batch = diagnostics.sample_batch(m, 4, 8)
    choice = diagnostics.actor_choice(m, batch)
    assert 0.0 <= choice["state_info"] <= np.log(2) and 0.0 <= choice["entropy"] <= np.log(2) + 1e-6
    last = [mod for mod in m.policy.ac.actor.net.modules() if isinstance(mod, torch.nn.Linear)][-1]
    with torch.no_grad():  # the same logits from every state: a committed actor blind to its input
        last.weight.zero_()
        last.bias.copy_(torch.tensor([4.0, -4.0]))
    blind = diagnostics.actor_choice(m, batch)
    assert blind["state_info"] == pytest.approx(0.0, abs=1e-6) and blind["entropy"] < 0.2
    with torch.no_grad():  # now the logits follow the observation (the last action, shown in the vector)
        last.weight.normal_(0.0, 3.0)
    assert diagnostics.actor_choice(m, batch)["state_info"] > 1e-3
