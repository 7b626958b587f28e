"""The auxiliaries wired into the learner: losses, gradient paths, GRL schedule, labels, logging."""

import csv
import threading

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure

from dreamer_plugin.auxiliary.config import AuxConfig
from dreamer_plugin.auxiliary.domain import HeldOutTownError
from dreamer_plugin.auxiliary.module import encoder_embed_dim
from dreamer_plugin.variants import VARIANT_CLASSES, AuxDreamer, DreamerDANN, SemAdvAux, SemRolloutAux

TINY = dict(size="debug", deter=64, hidden=64, units=64, stoch=4, classes=4, mlp_layers=1, head_layers=1,
            cnn_depth=4, batch_size=3, batch_length=12, prefill=40, train_ratio=9, sem_dim=32, ctx_dim=32,
            aux_hidden=32, adv_hidden=32, clip_pretrained=None, clip_batch_size=16, log_every=1)


class TownImageEnv(gym.Env):
    """Small camera-like env with town_gym's town infos: the town sets the image brightness."""

    def __init__(self, towns=("Town05", "Town06"), labels=(0, 1), size=32):
        self.observation_space = spaces.Box(0, 255, (size, size, 3), np.uint8)
        self.action_space = spaces.Discrete(4)
        self.towns, self.labels, self.size = towns, labels, size

    def _obs(self):
        img = np.full((self.size, self.size, 3), 50 + 100 * self.k, np.uint8)
        img[:, (3 * self.t) % self.size] = 255
        return img

    def _info(self):
        return {"town": self.towns[self.k], "domain_label": self.labels[self.k]}

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.k, self.t = int(self.np_random.integers(len(self.towns))), 0
        self.length = int(self.np_random.integers(8, 20))
        return self._obs(), self._info()

    def step(self, action):
        self.t += 1
        return self._obs(), float(action == 1), self.t >= self.length, False, self._info()


class NoInfoEnv(TownImageEnv):
    def _info(self):
        return {}


@pytest.fixture(scope="module")
def clip(make_memo_clip):
    return make_memo_clip(batch_size=16)


def _model(cls, env=None, clip=None, **kw):
    model = cls("CnnPolicy", env or TownImageEnv(), seed=0, **{**TINY, **kw})
    if clip is not None and model.auxiliaries is not None and model.auxiliaries.clip_key is not None:
        model.auxiliaries.set_embedder(clip)
    return model


def _filled(cls, clip=None, **kw):
    """A model whose replay holds a few episodes (prefill only, no update yet)."""
    model = _model(cls, clip=clip, prefill=10_000, **kw)
    model.learn(60)
    assert model._n_updates == 0
    return model


def _batch(model):
    cfg = model.cfg
    return model._batch_to_device(model.replay_buffer.sample(cfg.batch_size, cfg.batch_length))


def _grads(module):
    return [p.grad for p in module.parameters()]


def _nonzero(module):
    return any(g is not None and bool(g.abs().sum() > 0) for g in _grads(module))


def test_replay_carries_unit_norm_clip_targets_and_town_labels(clip):
    model = _filled(SemAdvAux, clip=clip)
    data, n = model.replay_buffer.data, int(model.replay_buffer.count[0])
    emb = data["clip_embed"][0, :n].astype(np.float32)
    assert data["clip_embed"].dtype == np.float16
    assert np.allclose(np.linalg.norm(emb, axis=1), 1.0, atol=3e-3)   # every stored step embedded
    assert set(np.unique(data["town_label"][0, :n])) <= {0, 1}
    assert np.all(data["town_mask"][0, :n] == 1)
    # the label belongs to the stored frame: brightness 50 is Town05 (0), 150 is Town06 (1)
    frames = data["obs/obs"][0, :n]                                    # channel-first after VecTransposeImage
    bright = np.median(frames.reshape(n, -1), axis=1)
    assert np.array_equal(data["town_label"][0, :n], (bright > 100).astype(np.int64))
    # the stored embedding is the one of the stored frame
    probe = [0, n // 2, n - 1]
    again = clip.embed(frames[probe])
    assert np.allclose(again.astype(np.float32), emb[probe], atol=3e-3)


def test_model_loss_adds_weighted_terms(clip):
    model = _filled(SemAdvAux, clip=clip)
    wm = model.policy.wm
    torch.manual_seed(0)
    batch = _batch(model)
    total, _, metrics = wm.loss(batch, progress=0.5)
    aux = {k: float(v) for k, v in metrics.items() if k.startswith("aux/")}
    weights = dict(dyn="dyn_scale", rep="rep_scale", dec="dec_scale", reward="reward_loss_scale",
                   cont="cont_scale")
    base = sum(getattr(model.cfg, w) * float(metrics[f"loss_{k}"]) for k, w in weights.items())
    assert aux["aux/loss_sem"] == pytest.approx(0.3 * aux["aux/sem"], rel=1e-5)
    assert aux["aux/loss_adv"] == pytest.approx(1.0 * aux["aux/adv"], rel=1e-5)
    assert float(total.detach()) == pytest.approx(base + aux["aux/loss_sem"] + aux["aux/loss_adv"], rel=1e-4)
    assert aux["aux/gamma"] == pytest.approx(2 / (1 + np.exp(-5)) - 1)
    for key in ("aux/adv_acc", "aux/probe_acc", "aux/probe_gain", "aux/sem_loss_h1", "aux/sem_valid_h5"):
        assert key in aux


def test_semantic_loss_reaches_encoder_rssm_and_heads_never_openclip(clip):
    zero_wm = dict(dyn_scale=0.0, rep_scale=0.0, dec_scale=0.0, reward_loss_scale=0.0, cont_scale=0.0)
    model = _filled(SemRolloutAux, clip=clip, **zero_wm)
    wm, aux = model.policy.wm, model.auxiliaries
    before = [p.detach().clone() for p in clip.parameters()][:3]
    total, _, metrics = wm.loss(_batch(model), progress=0.3)
    assert float(total.detach()) == pytest.approx(float(metrics["aux/loss_sem"]))    # only lambda_sem * L_sem
    total.backward()
    for part in (wm.cnn, wm.rssm.gru, wm.rssm.img_in_z, wm.rssm.obs_out_e, aux.p_sem, aux.m_ctx, aux.q_heads):
        assert _nonzero(part), part
    for part in (wm.cnn_dec, wm.reward_head, wm.cont_head):
        assert not _nonzero(part)
    assert all(p.grad is None and not p.requires_grad for p in clip.parameters())
    assert all(torch.equal(a, b) for a, b in zip(before, list(clip.parameters())[:3], strict=False))


@pytest.mark.parametrize("cls,adv_part", [(DreamerDANN, "f"), (SemAdvAux, "s")])
def test_grl_schedule_scales_the_reversed_gradient(cls, adv_part, clip):
    zero_wm = dict(dyn_scale=0.0, rep_scale=0.0, dec_scale=0.0, reward_loss_scale=0.0, cont_scale=0.0,
                   lambda_sem=0.0)
    model = _filled(cls, clip=clip, **zero_wm)
    wm, aux = model.policy.wm, model.auxiliaries
    assert aux.cfg.adv_input == adv_part
    batch = _batch(model)
    grads = {}
    for p in (0.0, 1.0):
        wm.zero_grad(set_to_none=True)
        torch.manual_seed(1)
        total, _, metrics = wm.loss(batch, progress=p)
        total.backward()
        assert _nonzero(aux.adversary)                 # the domain head always learns
        grads[p] = torch.cat([g.flatten() for g in _grads(wm.cnn) if g is not None] or [torch.zeros(1)])
    # p = 0: gamma = 0 blocks the reversed gradient; p = 1: gamma ~ 1 lets it reach the encoder
    assert float(grads[0.0].abs().sum()) == 0.0
    assert float(grads[1.0].abs().sum()) > 0.0


def test_adversary_reversal_sign_on_the_feature(clip):
    """d(loss)/d(s_t) through the GRL is -gamma times the head's plain gradient."""
    model = _filled(SemAdvAux, clip=clip)
    aux = model.auxiliaries
    feat = torch.randn(20, model.cfg.sem_dim, requires_grad=True)
    labels, mask = torch.randint(0, 2, (20,)), torch.ones(20)
    loss, _ = aux.adversary(feat, labels, mask, gamma=0.7)
    (g_rev,) = torch.autograd.grad(loss, feat)
    plain = torch.nn.functional.cross_entropy(aux.adversary.head(feat), labels)
    (g_plain,) = torch.autograd.grad(plain, feat)
    assert torch.allclose(g_rev, -0.7 * g_plain, atol=1e-6)


def test_held_out_towns_never_enter_town_supervised_training():
    held_out = TownImageEnv(towns=("Town03", "Town04"), labels=(-1, -1))
    with pytest.raises(HeldOutTownError, match="held out"):
        _model(DreamerDANN, env=held_out).learn(30)
    with pytest.raises(KeyError, match="domain_label"):
        _model(DreamerDANN, env=NoInfoEnv()).learn(30)
    # variants without town labels do not need them
    _model(VARIANT_CLASSES["semsty_noloss"], env=NoInfoEnv(), prefill=10_000).learn(30)


def test_semantic_rollout_needs_images():
    class VectorEnv(TownImageEnv):
        def __init__(self):
            super().__init__()
            self.observation_space = spaces.Box(-1, 1, (5,), np.float32)

        def _obs(self):
            return np.zeros(5, np.float32)

    with pytest.raises(ValueError, match="needs RGB camera observations"):
        SemAdvAux("MlpPolicy", VectorEnv(), **TINY)
    # the vision-free path works for the variants without semantic rollout
    model = VARIANT_CLASSES["sem_adv_only"]("MlpPolicy", VectorEnv(), seed=0, **{**TINY, "prefill": 20})
    model.learn(60)
    assert "aux/adv_acc" in model.last_metrics


def test_every_loss_term_gamma_and_probe_reach_the_sb3_logger(tmp_path, clip):
    model = _model(VARIANT_CLASSES["full_aux"], clip=clip)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(90, log_interval=1)
    with open(tmp_path / "progress.csv") as f:
        header = next(csv.reader(f))
    for key in ("loss_sem", "loss_adv", "loss_ctx_town", "sem", "adv", "ctx_town", "gamma", "adv_acc",
                "ctx_town_acc", "probe_acc", "probe_gain"):
        assert f"train/aux/{key}" in header, key
    assert 0.0 < model.last_metrics["aux/gamma"] <= 1.0
    # the paper's diagnostic figure from that log
    from dreamer_plugin.auxiliary.diagnostics import plot_training_diagnostics, read_progress

    cols = read_progress(tmp_path / "progress.csv", ("train/aux/sem", "train/aux/probe_gain"))
    assert np.isfinite(cols["train/aux/sem"]).any() and np.isfinite(cols["train/aux/probe_gain"]).any()
    png = plot_training_diagnostics({"full_aux": tmp_path / "progress.csv"}, tmp_path / "diag.png")
    assert png.stat().st_size > 1000


def test_encoder_embed_dim_matches_the_world_model(clip):
    model = _model(SemAdvAux, clip=clip)
    assert encoder_embed_dim(model.observation_space, model.cfg) == model.policy.wm.embed_dim
    assert model.auxiliaries.m_ctx.in_dim == model.policy.wm.embed_dim


def test_semantic_policy_feeds_s_t_to_actor_and_critic(clip):
    model = _model(VARIANT_CLASSES["policy_sem_noloss"], clip=clip)
    wm = model.policy.wm
    assert wm.ac_feature_dim == model.cfg.sem_dim
    assert model.policy.ac.actor is not None
    state = wm.rssm.initial(3)
    assert torch.allclose(wm.ac_feature(state), model.auxiliaries.p_sem(state.deter))
    std = _model(VARIANT_CLASSES["sem_adv_aux"], clip=clip)
    assert std.policy.wm.ac_feature_dim == std.cfg.deter + std.cfg.stoch * std.cfg.classes


def test_plain_variants_have_no_auxiliary_term():
    for name in ("dreamer_std", "dreamer_aug"):
        model = _model(VARIANT_CLASSES[name])
        assert model.auxiliaries is None and len(model.policy.wm.terms) == 0
    assert _model(VARIANT_CLASSES["dreamer_aug"]).cfg.augment
    assert isinstance(_model(AuxDreamer).cfg.sem_proj, bool)


def test_missing_openclip_weights_fail_before_the_first_step(monkeypatch):
    from dreamer_plugin.auxiliary.clip_targets import ENV_CACHE, ENV_WEIGHTS, OpenClipWeightsNotFound

    monkeypatch.delenv(ENV_WEIGHTS, raising=False)
    monkeypatch.delenv(ENV_CACHE, raising=False)
    model = _model(SemAdvAux, clip_pretrained="laion2b_s34b_b79k")
    with pytest.raises(OpenClipWeightsNotFound, match=ENV_WEIGHTS):
        model.learn(30)
    assert model.num_timesteps == 0
    # evaluation needs no OpenCLIP at all
    model.predict(model.get_env().reset(), episode_start=np.ones(1, bool))


def test_learner_rollout_mask_equals_the_episode_mask(clip):
    """The logged-action rollout the semantic loss uses drops exactly the boundary-crossing terms."""
    from dreamer_plugin.auxiliary.semantic_rollout import episode_mask

    model = _filled(SemAdvAux, clip=clip)
    wm = model.policy.wm
    is_first = torch.zeros(3, 12, dtype=torch.bool)
    is_first[:, 0] = True
    is_first[0, 4] = is_first[1, 10] = is_first[2, 1] = True
    embed = torch.randn(3, 12, wm.embed_dim)
    action = torch.nn.functional.one_hot(torch.randint(0, 4, (3, 12)), 4).float()
    prev = torch.cat([torch.zeros_like(action[:, :1]), action[:, :-1]], 1)
    with torch.no_grad():
        post, _ = wm.rssm.observe(embed, prev, is_first)
        rollout = wm.rssm.rollout_logged(post, action, is_first, 5)
    for h in range(1, 6):
        assert torch.equal(rollout.mask[h - 1].float(), episode_mask(is_first, h)), h


# ----- clip_pipeline: targets embedded in a background thread, written at fixed points -----
BATCH = TINY["clip_batch_size"]


class EmbeddedCount(BaseCallback):
    """After every env step: how many stored steps carry an OpenCLIP target (a non-zero row)."""

    def __init__(self):
        super().__init__()
        self.counts = []

    def _on_step(self):
        replay = self.model.replay_buffer
        emb = replay.data["clip_embed"][0, : int(replay.count[0])]
        self.counts.append(int(np.any(emb != 0, axis=1).sum()))
        return True


def _pipeline_run(clip, wrap, steps, callback=None, fail_on=None, **kw):
    model = SemAdvAux("CnnPolicy", TownImageEnv(), seed=0, **{**TINY, **kw})
    recorder = wrap(clip, fail_on=fail_on)
    model.auxiliaries._embedder = recorder  # set_embedder checks the type; the wrapper only records
    model.learn(steps, callback=callback)
    return model, recorder


def test_pipelined_targets_land_one_batch_later_from_the_openclip_thread(clip, wrap_recording):
    sync_count, piped_count = EmbeddedCount(), EmbeddedCount()
    sync, sync_rec = _pipeline_run(clip, wrap_recording, 70, sync_count, prefill=10_000)
    piped, piped_rec = _pipeline_run(
        clip, wrap_recording, 70, piped_count, prefill=10_000, clip_pipeline=True
    )
    # prefill only: the same random steps, so the same replay once learn has flushed
    for key in ("clip_embed", "obs/obs", "reward", "is_first"):
        assert np.array_equal(sync.replay_buffer.data[key], piped.replay_buffer.data[key]), key
    assert set(sync_rec.threads) == {threading.main_thread().name}
    # every full batch is embedded off the main thread; the final flush's remainder on it
    assert len(piped_rec.threads) >= 4
    assert all(name.startswith("openclip") for name in piped_rec.threads[:-1])
    assert piped_rec.threads[-1] == threading.main_thread().name
    # a batch's targets enter replay exactly when the next batch is queued
    sync_counts, piped_counts = np.array(sync_count.counts), np.array(piped_count.counts)
    assert sync_counts.max() > 2 * BATCH
    assert np.array_equal(piped_counts, np.maximum(sync_counts - BATCH, 0))


def test_pipelined_runs_with_updates_are_reproducible(clip, wrap_recording):
    a, _ = _pipeline_run(clip, wrap_recording, 90, clip_pipeline=True)
    b, _ = _pipeline_run(clip, wrap_recording, 90, clip_pipeline=True)
    assert a._n_updates > 0
    for (name, pa), pb in zip(a.policy.state_dict().items(), b.policy.state_dict().values(), strict=True):
        assert torch.equal(pa, pb), name
    assert np.array_equal(a.replay_buffer.data["clip_embed"], b.replay_buffer.data["clip_embed"])


def test_an_error_in_the_openclip_thread_reaches_learn(clip, wrap_recording):
    with pytest.raises(RuntimeError, match="embedding failed on purpose"):
        _pipeline_run(clip, wrap_recording, 70, prefill=10_000, clip_pipeline=True, fail_on=2)


def test_pipeline_needs_room_for_two_batches_in_replay():
    with pytest.raises(ValueError, match="replay_capacity >= 2 \\* clip_batch_size"):
        AuxConfig(clip_pipeline=True, clip_batch_size=64, replay_capacity=100)
    AuxConfig(clip_pipeline=True, clip_batch_size=64, replay_capacity=128)


def test_a_resumed_runs_logs_read_as_one(tmp_path):
    from cli.rundir import RunDir
    from dreamer_plugin.auxiliary.diagnostics import STEP_KEY, read_progress

    rd = RunDir(tmp_path / "run")

    def log(folder, rows):
        folder.mkdir(parents=True, exist_ok=True)
        lines = [f"{STEP_KEY},train/aux/sem"] + [f"{t},{v}" for t, v in rows]
        (folder / "progress.csv").write_text("\n".join(lines) + "\n")

    # killed after its checkpoint at 200 and at 1000; each resume repeats the steps after its checkpoint
    log(rd.logs, [(100, 1.0), (200, 2.0), (300, 3.0)])
    log(rd.logs / "resume_1000", [(1100, 6.0), (1200, 7.0)])
    log(rd.logs / "resume_200", [(250, 4.0), (1000, 5.0), (1100, 99.0)])
    logs = ["progress.csv", "resume_200/progress.csv", "resume_1000/progress.csv"]
    assert rd.progress_logs() == [rd.logs / p for p in logs]
    assert RunDir(str(rd.root)).progress_logs() == rd.progress_logs()  # a str path works too
    cols = read_progress(rd.progress_logs(), (STEP_KEY, "train/aux/sem"))
    assert cols[STEP_KEY].tolist() == [100, 200, 250, 1000, 1100, 1200]
    assert cols["train/aux/sem"].tolist() == [1.0, 2.0, 4.0, 5.0, 6.0, 7.0]
    with pytest.raises(ValueError, match=STEP_KEY):
        read_progress(rd.progress_logs(), ("train/aux/sem",))
