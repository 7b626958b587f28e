import json
import sys

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback, EvalCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.logger import configure
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

from dreamer_plugin import DreamerConfig, DreamerV3, FieldSpec, LossTerm, TermOutput, make_config
from dreamer_plugin.augment import augment_images
from dreamer_plugin.rssm import RSSM
from dreamer_plugin.world_model import ObsLayout

TINY = dict(
    deter=32,
    hidden=32,
    units=32,
    stoch=4,
    classes=4,
    mlp_layers=1,
    head_layers=1,
    cnn_depth=4,
    batch_size=4,
    batch_length=8,
    prefill=40,
    train_ratio=16,
    imag_horizon=5,
    log_every=1,
)


class ImageEnv(gym.Env):
    """Tiny image task: the frame's brightness is the step count; reward for action 1 on odd steps."""

    def __init__(self, size=16, dict_obs=False, channel_first=False):
        shape = (3, size, size) if channel_first else (size, size, 3)
        img = spaces.Box(0, 255, shape, np.uint8)
        self.dict_obs = dict_obs
        self.observation_space = (
            spaces.Dict({"image": img, "vec": spaces.Box(-1, 1, (2,), np.float32)}) if dict_obs else img
        )
        self.action_space = spaces.Discrete(2)
        self.shape = shape

    def _obs(self):
        img = np.full(self.shape, 10 * self.t, np.uint8)
        if self.dict_obs:
            return {"image": img, "vec": np.array([self.t / 10, -1], np.float32)}
        return img

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self._obs(), {}

    def step(self, action):
        self.t += 1
        reward = float(action == self.t % 2)
        return self._obs(), reward, self.t >= 12, False, {}


def tiny(policy="MlpPolicy", env="CartPole-v1", seed=0, **kw):
    return DreamerV3(policy, env, seed=seed, size="debug", **{**TINY, **kw})


# ---------------------------------------------------------------- errors
def test_bad_inputs_give_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="MlpPolicy"):
        DreamerV3("LstmPolicy", "CartPole-v1")
    with pytest.raises(TypeError, match=r"'detr' \(did you mean 'deter'\?\).*Valid keys: deter"):
        DreamerV3("MlpPolicy", "CartPole-v1", detr=64)
    with pytest.raises(ValueError, match="Unknown size"):
        make_config("huge")
    with pytest.raises(ValueError, match="CnnPolicy needs"):
        DreamerV3("CnnPolicy", "CartPole-v1", **TINY)
    with pytest.raises(ValueError, match="MultiInputPolicy"):
        DreamerV3("MlpPolicy", ImageEnv(dict_obs=True), **TINY)
    with pytest.raises(FileNotFoundError, match="No DreamerV3 checkpoint"):
        DreamerV3.load(tmp_path / "nothing_here")
    with pytest.raises(ValueError, match="must be > 0"):
        make_config("debug", deter=0)


def test_renamed_keys_name_their_new_spelling():
    with pytest.raises(TypeError, match=r"'preset' \(renamed 'size'\)"):
        DreamerV3("MlpPolicy", "CartPole-v1", preset="debug")
    with pytest.raises(TypeError, match=r"'reward_scale' \(renamed 'reward_loss_scale'\)"):
        make_config("debug", reward_scale=2.0)
    with pytest.raises(TypeError, match=r"'torch_threads' \(removed: the caller sets torch.set_num_threads"):
        make_config("debug", torch_threads=1)


def test_agent_leaves_the_thread_count_to_the_caller():
    torch.set_num_threads(2)
    try:
        tiny()
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(1)


def test_sizes_and_config():
    for name in ("debug", "small", "medium", "large", "paper"):
        cfg = make_config(name)
        # the CPU size's critic learns 10x faster (a few thousand updates; docs/dreamer.md)
        assert cfg.model_lr == 1e-4 and cfg.actor_lr == 3e-5
        assert cfg.critic_lr == (3e-4 if name == "debug" else 3e-5)
        assert (
            cfg.model_eps == 1e-8
            and cfg.actor_eps == 1e-5
            and cfg.model_clip == 1000
            and cfg.actor_clip == 100
        )
        assert cfg.free_bits == 1.0 and cfg.dyn_scale == 0.5 and cfg.rep_scale == 0.1 and cfg.bins == 255
        assert cfg.imag_horizon == 15 and cfg.return_lambda == 0.95 and cfg.discount == 0.997
        assert cfg.actor_entropy == 3e-4 and cfg.unimix == 0.01 and cfg.replay_capacity == 100_000
    paper = make_config("paper")
    assert (paper.deter, paper.hidden, paper.stoch, paper.classes) == (4096, 1024, 32, 32)
    assert (paper.batch_size, paper.batch_length) == (16, 64)
    with pytest.raises(dataclasses_error()):
        paper.deter = 3


def test_one_default_size_the_papers():
    import inspect

    from dreamer_plugin.config import DEFAULT_SIZE, SIZES, DreamerConfig
    from dreamer_plugin.variants import SemAdvAux

    assert DEFAULT_SIZE == "paper"
    sizes = {k: SIZES["paper"][k] for k in ("deter", "hidden", "stoch", "classes", "units", "cnn_depth")}
    plain = DreamerConfig()
    assert {k: getattr(plain, k) for k in sizes} == sizes == {k: getattr(make_config(), k) for k in sizes}
    assert make_config() == make_config("paper")
    for cls in (DreamerV3, SemAdvAux):  # the agents name no default of their own
        assert inspect.signature(cls.__init__).parameters["size"].default == DEFAULT_SIZE


def dataclasses_error():
    import dataclasses

    return dataclasses.FrozenInstanceError


# ---------------------------------------------------------------- determinism and persistence
def test_same_seed_gives_identical_first_losses():
    runs = []
    for _ in range(2):
        m = tiny(seed=7)
        m.learn(41)  # prefill of 40 steps, then the first update(s)
        first = dict(m.last_metrics)
        runs.append((first, m.train_step()))
    (a1, a2), (b1, b2) = runs
    assert a1.keys() == b1.keys() and len(a1) > 10
    for k in a1:
        assert a1[k] == b1[k], k
    for k in a2:
        assert torch.equal(torch.as_tensor(a2[k]), torch.as_tensor(b2[k])), k
    other = tiny(seed=8)
    other.learn(41)
    assert other.last_metrics["loss_model"] != a1["loss_model"]


def test_same_seed_learn_gives_identical_weights_and_replay():
    """A learn over episode ends in two envs, with updates, ends bit-identical for one seed."""

    def run():
        m = tiny(env=DummyVecEnv([lambda: gym.make("CartPole-v1")] * 2), seed=3)
        m.learn(120)
        return m

    a, b = run(), run()
    assert a._episode_num >= 2 and a._n_updates >= 20
    assert (a.num_timesteps, a._n_updates, a._episode_num) == (b.num_timesteps, b._n_updates, b._episode_num)
    for (k, va), vb in zip(a.policy.state_dict().items(), b.policy.state_dict().values(), strict=True):
        assert torch.equal(va, vb), k
    for k, va in a.replay_buffer.data.items():
        np.testing.assert_array_equal(va, b.replay_buffer.data[k], err_msg=k)
    assert a.last_metrics == b.last_metrics


def test_save_load_identical_predictions_and_next_losses(tmp_path):
    m = tiny(seed=1)
    m.learn(80)
    m.save(tmp_path / "ckpt")
    m.save_replay(tmp_path / "replay")
    assert (tmp_path / "ckpt.pt").exists()
    saved_cfg = json.loads((tmp_path / "ckpt.config.json").read_text())
    assert saved_cfg["deter"] == 32 and saved_cfg["policy"] == "MlpPolicy"
    obs = np.random.default_rng(0).normal(size=(5, 4)).astype(np.float32)
    act_a, state_a = m.predict(obs, deterministic=True)
    next_a = m.train_step()
    loaded = DreamerV3.load(tmp_path / "ckpt", env=gym.make("CartPole-v1"))
    loaded.load_replay(tmp_path / "replay.npz")
    assert loaded.cfg == m.cfg and loaded.num_timesteps == 80 and loaded._n_updates == m._n_updates - 1
    act_b, state_b = loaded.predict(obs, deterministic=True)
    np.testing.assert_array_equal(act_a, act_b)
    for sa, sb in zip(state_a, state_b, strict=True):
        np.testing.assert_array_equal(sa, sb)
    next_b = loaded.train_step()
    for k in next_a:
        assert torch.equal(torch.as_tensor(next_a[k]), torch.as_tensor(next_b[k])), k
    # training continues from the loaded counters
    loaded.learn(10, reset_num_timesteps=False)
    assert loaded.num_timesteps == 90
    # loading without an env still predicts
    bare = DreamerV3.load(tmp_path / "ckpt.pt")
    np.testing.assert_array_equal(bare.predict(obs, deterministic=True)[0], act_a)


def test_format_1_checkpoint_loads_with_todays_keys(tmp_path):
    m = tiny(seed=1, reward_loss_scale=0.5)
    m.learn(50)
    m.save(tmp_path / "new.pt")
    payload = torch.load(tmp_path / "new.pt", weights_only=True)
    # format 1 spelled the reward head's weight reward_scale and kept torch_threads in the config
    config = payload["config"]
    payload["config"] = {("reward_scale" if k == "reward_loss_scale" else k): v for k, v in config.items()}
    payload["config"]["torch_threads"] = 1
    payload["format"] = 1  # which pickled the spaces themselves
    payload["observation_space"], payload["action_space"] = m.observation_space, m.action_space
    torch.save(payload, tmp_path / "old.pt")
    old = DreamerV3.load(tmp_path / "old.pt")
    assert old.cfg == m.cfg and old.cfg.reward_loss_scale == 0.5
    obs = np.zeros((3, 4), np.float32)
    (act_old, state_old), (act_new, state_new) = (x.predict(obs, deterministic=True) for x in (old, m))
    np.testing.assert_array_equal(act_old, act_new)
    np.testing.assert_array_equal(state_old[0], state_new[0])
    payload["format"] = 4
    torch.save(payload, tmp_path / "future.pt")
    with pytest.raises(ValueError, match="format 4 holds pickled objects"):
        DreamerV3.load(tmp_path / "future.pt")


# ---------------------------------------------------------------- acting
def test_predict_carries_state_and_evaluate_policy_works():
    m = tiny(seed=2)
    m.learn(60)
    env = gym.make("CartPole-v1")
    obs, _ = env.reset(seed=0)
    a0, s0 = m.predict(obs, deterministic=True)
    assert np.ndim(a0) == 0 and s0[0].shape == (1, 32) and s0[1].shape == (1, 4, 4) and s0[2].shape == (1, 2)
    # episode_start resets to the initial state: same as starting with state=None
    a1, s1 = m.predict(obs, state=s0, episode_start=np.array([True]), deterministic=True)
    np.testing.assert_array_equal(s1[0], s0[0])
    # without the reset the state moves on
    _, s2 = m.predict(obs, state=s0, episode_start=np.array([False]), deterministic=True)
    assert not np.allclose(s2[0], s0[0])
    # batched, per-env resets
    batch = np.stack([obs, obs])
    _, sb = m.predict(
        batch,
        state=(
            np.concatenate([s0[0], s2[0]]),
            np.concatenate([s0[1], s2[1]]),
            np.concatenate([s0[2], s2[2]]),
        ),
        episode_start=np.array([True, False]),
        deterministic=True,
    )
    np.testing.assert_allclose(sb[0][0], s0[0][0], atol=1e-6)
    mean, std = evaluate_policy(m, Monitor(gym.make("CartPole-v1")), n_eval_episodes=3, deterministic=True)
    assert mean > 0
    mean, _ = evaluate_policy(
        m, DummyVecEnv([lambda: Monitor(gym.make("CartPole-v1"))] * 2), n_eval_episodes=4
    )
    assert mean > 0


def test_learn_with_sb3_callbacks_logger_and_progress_bar(tmp_path):
    m = tiny(seed=3)
    m.set_logger(configure(str(tmp_path / "log"), ["stdout", "csv", "tensorboard"]))
    calls = []

    def fn(locals_, globals_):
        calls.append(locals_["self"].num_timesteps)
        return True

    ckpt = CheckpointCallback(save_freq=50, save_path=str(tmp_path / "ckpt"), save_replay_buffer=True)
    evalcb = EvalCallback(
        Monitor(gym.make("CartPole-v1")),
        eval_freq=60,
        n_eval_episodes=2,
        best_model_save_path=str(tmp_path / "best"),
        log_path=str(tmp_path / "eval"),
    )
    m.learn(120, callback=CallbackList([ckpt, evalcb]), log_interval=1, progress_bar=True)
    m.learn(20, callback=fn, reset_num_timesteps=False)
    assert calls and calls[-1] == 140
    files = sorted(p.name for p in (tmp_path / "ckpt").iterdir())
    assert "rl_model_100_steps.zip" in files and "rl_model_replay_buffer_100_steps.npz" in files
    assert (tmp_path / "best" / "best_model.pt").exists()
    assert np.load(tmp_path / "eval" / "evaluations.npz")["results"].shape == (2, 2)
    csv = (tmp_path / "log" / "progress.csv").read_text()
    assert "train/loss_model" in csv and "rollout/ep_rew_mean" in csv
    assert json.loads((tmp_path / "log" / "config.json").read_text())["deter"] == 32
    assert any(p.name.startswith("events") for p in (tmp_path / "log").iterdir())
    back = DreamerV3.load(tmp_path / "ckpt" / "rl_model_100_steps.zip")
    assert back.num_timesteps == 100
    stop = CallbackList([CheckpointCallback(1000, str(tmp_path / "x")), _Stopper(30)])
    m.learn(500, callback=stop)
    assert m.num_timesteps == 30


def test_logged_training_metrics_are_means_over_their_log_window(tmp_path):
    m = tiny(seed=1, log_every=3)
    m.set_logger(configure(str(tmp_path), ["csv"]))
    done = []

    def scripted_update():
        done.append(len(done) + 1)
        m._n_updates += 1
        n = done[-1]
        return {"x": torch.tensor(float(n)), "y": 10.0 * n, **({"z": float(n)} if n % 3 == 0 else {})}

    m.train_step = scripted_update
    recorded, real_record = [], m.logger.record

    def record(key, value, exclude=None):
        recorded.append((key, value))
        real_record(key, value, exclude)

    m.logger.record = record
    m.learn(80)
    assert len(done) >= 6
    xs = [v for k, v in recorded if k == "train/x"]
    ys = [v for k, v in recorded if k == "train/y"]
    # update 1 alone, then the windows (2, 3), (4, 5, 6), ...: every log_every-th update records
    want = [1.0] + [float(np.mean(range(max(2, n - 2), n + 1))) for n in range(3, len(done) + 1, 3)]
    assert xs == want and ys == [10 * w for w in want]
    # a metric that only some updates report is the mean over those
    assert [v for k, v in recorded if k == "train/z"] == [float(n) for n in range(3, len(done) + 1, 3)]
    assert m.last_metrics["x"] == want[-1] and m.last_metrics["y"] == 10 * want[-1]


class _Stopper(BaseCallback):
    def __init__(self, at):
        super().__init__()
        self.at = at

    def _on_step(self):
        return self.num_timesteps < self.at


def test_cnn_dict_box_and_vec_envs(tmp_path):
    # channel-last image env: SB3 wraps it in VecTransposeImage, the model sees (C, H, W)
    m = tiny("CnnPolicy", ImageEnv(), prefill=30)
    assert m.observation_space.shape == (3, 16, 16) and m.policy.wm.layout.channel_first == (True,)
    m.learn(50)
    frame_hwc = ImageEnv().reset()[0]
    a_hwc, _ = m.predict(frame_hwc, deterministic=True)  # a raw channel-last frame is accepted too
    a_chw, _ = m.predict(np.moveaxis(frame_hwc, -1, 0), deterministic=True)
    assert a_hwc == a_chw
    # a channel-first env is left as it is
    m2 = tiny("CnnPolicy", ImageEnv(channel_first=True), prefill=30, augment=True)
    m2.learn(40)
    # dict observations: image + vector
    m3 = tiny("MultiInputPolicy", ImageEnv(dict_obs=True), prefill=30)
    m3.learn(40)
    obs = ImageEnv(dict_obs=True).reset()[0]
    assert m3.predict(obs)[0] in (0, 1)
    m3.save(tmp_path / "dict")
    DreamerV3.load(tmp_path / "dict", env=ImageEnv(dict_obs=True)).learn(10)
    # continuous actions, two envs in a DummyVecEnv
    venv = DummyVecEnv([lambda: gym.make("Pendulum-v1")] * 2)
    m4 = tiny("MlpPolicy", venv, prefill=30)
    m4.learn(60)
    act, _ = m4.predict(np.zeros((2, 3), np.float32))
    assert act.shape == (2, 1) and (np.abs(act) <= 2.0).all()
    assert m4.replay_buffer.n_envs == 2 and len(m4.replay_buffer) >= 60


def test_subproc_vec_env():
    venv = SubprocVecEnv([lambda: gym.make("CartPole-v1")] * 2)
    try:
        m = tiny("MlpPolicy", venv, prefill=20)
        m.learn(60)
        assert m.num_timesteps == 60 and m._n_updates > 0
    finally:
        venv.close()


def test_obs_layout_both_image_orders():
    hwc = ObsLayout.from_space(spaces.Box(0, 255, (64, 48, 3), np.uint8))
    chw = ObsLayout.from_space(spaces.Box(0, 255, (3, 64, 48), np.uint8))
    assert hwc.image_shape == chw.image_shape == (3, 64, 48)
    assert hwc.channel_first == (False,) and chw.channel_first == (True,)
    vec = ObsLayout.from_space(spaces.Box(-1, 1, (5,), np.float32))
    assert vec.image_keys == () and vec.vector_dims == (5,)


def test_augment_images():
    g = torch.Generator().manual_seed(0)
    x = torch.rand(4, 3, 3, 16, 16, generator=g)
    y = augment_images(x, 0.2, 0.2, 0.2, 1.0, 0.01, generator=torch.Generator().manual_seed(1))
    z = augment_images(x, 0.2, 0.2, 0.2, 1.0, 0.01, generator=torch.Generator().manual_seed(1))
    assert y.shape == x.shape and torch.equal(y, z) and not torch.allclose(x, y)
    assert y.min() >= 0 and y.max() <= 1
    same = augment_images(x, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert torch.allclose(same, x, atol=1e-6)


# ---------------------------------------------------------------- extension points (the auxiliaries' hooks)
def test_rollout_logged_masks_episode_boundaries():
    torch.manual_seed(0)
    rssm = RSSM(6, 2, 8, 8, 2, 3, 0.01)
    B, T, H = 2, 6, 3
    is_first = torch.zeros(B, T, dtype=torch.bool)
    is_first[:, 0] = True
    is_first[1, 3] = True
    post, _ = rssm.observe(torch.randn(B, T, 6), torch.zeros(B, T, 2), is_first)
    out = rssm.rollout_logged(post, torch.randn(B, T, 2), is_first, H)
    assert out.states.deter.shape == (H, B, T, 8) and out.mask.shape == (H, B, T)
    m = out.mask
    for h in range(1, H + 1):
        for t in range(T):
            assert m[h - 1, 0, t] == float(t + h < T)
            crosses = any(is_first[1, k] for k in range(t + 1, min(t + h, T - 1) + 1))
            assert m[h - 1, 1, t] == float(t + h < T and not crosses), (h, t)
    # step 1 of the rollout equals one prior step from the posterior under the logged action
    action = torch.randn(B, T, 2)
    rssm.eval()
    out = rssm.rollout_logged(post.detach(), action, is_first, 1, sample=False)
    s = post.detach().map(lambda x: x[:, 2])
    ref = rssm.img_step(s, action[:, 2], sample=False)
    assert torch.allclose(out.states.deter[0, :, 2], ref.deter, atol=1e-6)


class CountTerm(LossTerm):
    name = "count"

    def __init__(self, deter):
        super().__init__()
        self.proj = torch.nn.Linear(deter, 3)
        self.calls = 0
        self.shapes = None

    def replay_fields(self):
        return {"label": FieldSpec((), "int64", default=-1), "emb": FieldSpec((5,), "float16")}

    def record(self, obs, infos):
        n = obs["obs"].shape[0]
        return {"label": np.full(n, 1), "emb": np.ones((n, 5), np.float16)}

    def features(self):
        return {"g": 3}

    def feature(self, name, state):
        return self.proj(state.deter)

    def forward(self, ctx):
        self.calls += 1
        self.shapes = {
            "deter": tuple(ctx.post.deter.shape),
            "stoch": tuple(ctx.post.stoch.shape),
            "embed": tuple(ctx.embed.shape),
            "label": tuple(ctx.batch["label"].shape),
            "emb_dtype": ctx.batch["emb"].dtype,
            "progress": ctx.progress,
        }
        assert (ctx.batch["label"] == 1).all()
        loss = (self.proj(ctx.post.deter) ** 2).mean()
        return TermOutput({"sq": 0.5 * loss}, {"label_mean": ctx.batch["label"].float().mean()})


class CountDreamer(DreamerV3):
    def build_terms(self):
        return [CountTerm(self.cfg.deter)]


def test_loss_term_hook_replay_fields_and_feature_switch(tmp_path):
    m = CountDreamer("MlpPolicy", "CartPole-v1", seed=0, size="debug", **TINY, ac_input="g")
    term = m.policy.wm.terms["count"]
    assert m.policy.ac.actor.net.body[0].in_features == 3  # the actor consumes the term's feature
    assert "label" in m.replay_buffer.fields and m.replay_buffer.data["emb"].dtype == np.float16
    m.learn(60)
    assert term.calls == m._n_updates > 0
    assert term.shapes["deter"] == (4, 8, 32) and term.shapes["stoch"] == (4, 8, 4, 4)
    assert term.shapes["label"] == (4, 8) and term.shapes["emb_dtype"] == torch.float16
    assert 0 < term.shapes["progress"] <= 1
    assert "count/loss_sq" in m.last_metrics and m.last_metrics["count/label_mean"] == 1.0
    # the term's parameters are trained by the model optimiser
    opt_params = {id(p) for g in m.model_opt.param_groups for p in g["params"]}
    assert all(id(p) in opt_params for p in term.parameters())
    m.save(tmp_path / "c")
    back = CountDreamer.load(tmp_path / "c")
    assert back.cfg.ac_input == "g" and "count" in back.policy.wm.terms
    with pytest.raises(ValueError, match="ac_input='nope' is not provided; available: f, g"):
        CountDreamer("MlpPolicy", "CartPole-v1", **TINY, ac_input="nope")


def test_config_subclass_for_extensions():
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class MyConfig(DreamerConfig):
        lambda_extra: float = 0.3

    cfg = make_config("debug", config_class=MyConfig, lambda_extra=1.0)
    assert cfg.lambda_extra == 1.0 and cfg.deter == 128
    with pytest.raises(TypeError, match="lambda_extra"):
        make_config("debug", config_class=MyConfig, lambda_extr=1.0)


# ---------------------------------------------------------------- town_gym
def _town_env(**kwargs):
    import town_gym  # noqa: F401  (registers the ids; an env regression fails the test)

    return gym.make("TownGym/Town05-v0", **kwargs)


@pytest.mark.parametrize("observation", ["state", "camera"])
def test_tiny_learn_on_town_gym(observation):
    env = _town_env(observation=observation)
    space = env.observation_space
    policy = (
        "MultiInputPolicy"
        if isinstance(space, spaces.Dict)
        else ("CnnPolicy" if ObsLayout.from_space(space).image_keys else "MlpPolicy")
    )
    assert (policy == "CnnPolicy") == (observation == "camera")
    m = DreamerV3(policy, env, seed=0, size="debug", **{**TINY, "prefill": 30})
    m.learn(60)
    assert m.num_timesteps == 60 and m._n_updates > 0
    action, _ = m.predict(env.reset(seed=0)[0], deterministic=True)
    assert env.action_space.contains(action)


def test_continuous_town_gym_actions_as_dreamerv3_takes_box_actions():
    """``action="continuous"``: a bounded-normal actor (tanh mean, std in [0.1, 1]) whose samples are
    clipped to [-1, 1]; the replay stores the action vector itself, not a one-hot."""
    env = _town_env(observation="state", action="continuous")
    m = DreamerV3("MlpPolicy", env, seed=0, size="debug", **{**TINY, "prefill": 30})
    assert not m.policy.ac.actor.discrete and m.policy.ac.actor.act_dim == 2
    m.learn(60)
    assert m.num_timesteps == 60 and m._n_updates > 0
    stored = m.replay_buffer.data["action"][0, :60]
    assert stored.shape == (60, 2) and np.abs(stored).max() <= 1.0
    assert not np.isin(stored, (0.0, 1.0)).all()  # vectors in [-1, 1], not one-hot codes
    obs = env.reset(seed=0)[0]
    for deterministic in (True, False):
        action, _ = m.predict(obs, deterministic=deterministic)
        assert action.shape == (2,) and action.dtype == np.float32 and env.action_space.contains(action)
    env.step(action)  # the env drives it


# ---------------------------------------------------------------- GPU-path options on the CPU
# bf16 autocast, channels-last and compiled RSSM loops change no result beyond a tolerance; float32
# on the CPU is the reference (bf16 autocast works on the CPU too).
LOSSES = ("loss_model", "loss_dec", "loss_reward", "loss_cont", "loss_actor", "loss_critic", "value")


def _first_update(**options):
    """Losses of the first update of a tiny image agent on a fixed replay, and the agent."""
    model = tiny("MultiInputPolicy", ImageEnv(size=16, dict_obs=True), seed=3, train_ratio=0, **options)
    model.learn(40)  # prefill only: the same replay for every option
    torch.manual_seed(7)
    model.replay_buffer.rng = np.random.default_rng(7)
    metrics = model.train_step()
    return {k: float(metrics[k]) for k in LOSSES}, model


@pytest.fixture(scope="module")
def fp32_reference():
    return _first_update()[0]


@pytest.mark.parametrize(
    "options, rtol",
    [
        (dict(channels_last=True), 1e-4),
        (dict(compile_rssm=True), 1e-4),
        (dict(precision="bfloat16"), 0.05),  # 8-bit mantissa in the matrix products
    ],
)
def test_option_changes_no_result_beyond_tolerance(fp32_reference, options, rtol):
    got, model = _first_update(**options)
    for key, ref in fp32_reference.items():
        assert got[key] == pytest.approx(ref, rel=rtol, abs=1e-3 if rtol > 1e-3 else 1e-5), key
    for _ in range(2):  # and it keeps training
        assert np.isfinite(float(model.train_step()["loss_model"]))


def test_bf16_keeps_parameters_and_distributions_in_float32():
    _, model = _first_update(precision="bfloat16")
    assert all(p.dtype == torch.float32 for p in model.policy.parameters())
    feat = torch.randn(3, model.policy.wm.ac_feature_dim)
    with model._autocast():
        dist = model.policy.ac.actor.dist(feat)
        value = model.policy.ac.twohot.mean(model.policy.ac.critic(feat))
    assert dist.logits.dtype == torch.float32 and value.dtype == torch.float32


def test_gpu_options_are_checked():
    with pytest.raises(ValueError, match="precision"):
        tiny(precision="fp16")


# ---------------------------------------------------------------- allocator
_TUNE_MALLOC_CHECK = """
import ctypes, os, sys, torch
os.environ["DREAMER_TUNE_MALLOC"] = sys.argv[1]
from dreamer_plugin.agent import tune_malloc
print(int(tune_malloc()), int(tune_malloc()))  # applied, and idempotent
class Info(ctypes.Structure):  # glibc's struct mallinfo2
    _fields_ = [(k, ctypes.c_size_t) for k in
                ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks",
                 "fordblks", "keepcost")]
libc = ctypes.CDLL("libc.so.6")
libc.mallinfo2.restype = Info
before = libc.mallinfo2()
x = torch.empty(16 * 2**20).fill_(1.0)  # 64 MiB
during = libc.mallinfo2()
del x
after = libc.mallinfo2()
# the bytes it added to mmap'ed blocks while it lived, and to the heap that is kept after its free
print(during.hblkhd - before.hblkhd, after.arena - before.arena)
"""


def _malloc_check(tune: str) -> list[int]:
    import subprocess

    res = subprocess.run(
        [sys.executable, "-c", _TUNE_MALLOC_CHECK, tune], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stderr[-2000:]
    return [int(v) for v in res.stdout.split()]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc mallopt is Linux-only")
def test_tune_malloc_serves_big_tensors_from_the_heap_and_keeps_them_after_free():
    """After tune_malloc a 64 MiB tensor comes from the heap, not a fresh mmap, and its memory stays
    in the heap once freed (so the next update reuses it without page faults); glibc's default maps
    it separately and unmaps it at free. Read from glibc's own counters (mallinfo2), not from page
    faults, which the kernel's reclaim also causes.

    In fresh processes: the suite itself runs with ``DREAMER_TUNE_MALLOC=0`` (tests/conftest.py),
    and mallopt's settings cannot be undone within a process.
    """
    mib64 = 64 * 2**20
    applied, again, mapped, kept = _malloc_check("1")
    assert applied == again == 1
    # the heap grows by the block less whatever free space its top already had (a few KiB)
    assert mapped < mib64 and kept > mib64 // 2, (mapped, kept)
    applied, again, mapped, kept = _malloc_check("0")  # the default: what the tuning changes
    assert applied == again == 0
    assert mapped >= mib64 and kept < mib64 // 2, (mapped, kept)


# ---------------------------------------------------------------- prefill
class _Countdown(gym.Env):
    """Episodes of 13 steps over 50 actions; records every action it is given."""

    observation_space = spaces.Box(-1, 1, (2,), np.float32)
    action_space = spaces.Discrete(50)

    def __init__(self):
        self.actions, self.starts = [], []

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        self.starts.append(len(self.actions))
        return np.zeros(2, np.float32), {}

    def step(self, action):
        self.actions.append(int(action))
        self.t += 1
        return np.zeros(2, np.float32), 0.0, self.t >= 13, False, {}


def _held_draws(acts, starts, first, end, hold):
    """The steps in first..end-1 where a held run may start (asserting the action holds between)."""
    draws = [first]
    for t in range(first + 1, end):
        if t in starts or t - draws[-1] == hold:
            draws.append(t)
        else:
            assert acts[t] == acts[t - 1], (t, acts[t - 1 : t + 1])
    return draws


def test_prefill_hold_holds_each_random_action_and_redraws_at_episode_starts():
    env = _Countdown()
    m = tiny(env=env, prefill=60, prefill_hold=5, train_ratio=0)
    m.learn(60)
    acts = env.actions
    assert len(acts) == 60
    # the held runs: an action may change only at an episode start or 5 steps after the last draw
    draws = _held_draws(acts, set(env.starts), 0, 60, 5)
    assert 13 in draws and 26 in draws and 5 in draws
    # the draws are uniform random: over 50 actions, 15 or more draws are rarely all one value
    assert len({acts[t] for t in draws}) > 5
    # the default redraws every step, as DreamerV3's prefill does
    env1 = _Countdown()
    tiny(env=env1, prefill=60, train_ratio=0).learn(60)
    assert sum(a == b for a, b in zip(env1.actions, env1.actions[1:], strict=False)) < 10
    with pytest.raises(ValueError, match="prefill_hold must be an integer >= 1, got 0"):
        DreamerConfig(prefill_hold=0)


def test_explore_holds_random_actions_after_prefill_and_never_in_predict():
    env = _Countdown()
    m = tiny(env=env, prefill=10, explore_prob=1.0, explore_hold=4, train_ratio=0)
    m.learn(70)
    acts = env.actions
    assert len(acts) == 70
    # after prefill every step belongs to an exploration run: an action changes only at an
    # episode start or 4 steps after the last draw (prob 1 starts a new run as one ends)
    draws = _held_draws(acts, set(env.starts), 10, 70, 4)
    assert len({acts[t] for t in draws}) > 5
    # predict (validation, eval) takes the actor's samples, not the held runs
    obs = np.zeros((1, 2), np.float32)
    state, start, seen = None, np.ones(1, bool), []
    for _ in range(40):
        a, state = m.predict(obs, state, start)
        seen.append(int(a[0]))
        start = np.zeros(1, bool)
    assert sum(x == y for x, y in zip(seen, seen[1:], strict=False)) < 15
    with pytest.raises(ValueError, match="explore_hold must be an integer >= 1, got 0"):
        DreamerConfig(explore_hold=0)
    for bad in (1.5, -0.1, "0.1", True):
        with pytest.raises(ValueError, match=r"explore_prob must be in \[0, 1\], got"):
            DreamerConfig(explore_prob=bad)

