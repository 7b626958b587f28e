"""``DreamerConfig.encoder_keys`` / ``decoder_keys``: the world model on some observation keys, replay on all.

A state-only world model on town_gym's ``observation="dict"`` (camera + privileged state) keeps
the camera frame in replay, where the semantic variants' OpenCLIP targets are embedded from it.
Tiny sizes, a few env steps, a few learner updates.
"""

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces

import town_gym  # noqa: F401  (registers the ids)
from dreamer_plugin import DreamerV3
from dreamer_plugin.auxiliary.module import encoder_embed_dim
from dreamer_plugin.config import make_config
from dreamer_plugin.variants import SemAdvAux

SIZE = 32
TINY = dict(size="debug", deter=32, hidden=32, units=32, stoch=4, classes=4, mlp_layers=1, head_layers=1,
            cnn_depth=4, batch_size=2, batch_length=8, prefill=24, train_ratio=8)
AUX_TINY = dict(sem_dim=16, ctx_dim=16, aux_hidden=16, adv_hidden=16, clip_pretrained=None,
                clip_batch_size=16)
STATE_ONLY = dict(encoder_keys="state", decoder_keys="state")
STEPS = 40  # 24 prefill steps, then 16 steps at 8 replayed steps each: 8 updates of 2 x 8


class CameraStateEnv(gym.Env):
    """A camera frame (uint8, brightness set by the step) and a state vector; Discrete(3)."""

    def __init__(self):
        self.observation_space = spaces.Dict({
            "camera": spaces.Box(0, 255, (SIZE, SIZE, 3), np.uint8),
            "state": spaces.Box(-10.0, 10.0, (5,), np.float32),
        })
        self.action_space = spaces.Discrete(3)

    def _obs(self):
        frame = np.full((SIZE, SIZE, 3), (20 * self.t) % 256, np.uint8)
        return {"camera": frame, "state": np.linspace(-1, 1, 5, dtype=np.float32) * self.t}

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self._obs(), {}

    def step(self, action):
        self.t += 1
        return self._obs(), float(action == 1), self.t >= 12, False, {}


def town_env():
    return gym.make("TownGym/Town05-v0", observation="dict", camera={"width": SIZE, "height": SIZE},
                    max_steps=40)


def _batch(model):
    cfg = model.cfg
    return model._batch_to_device(model.replay_buffer.sample(cfg.batch_size, cfg.batch_length))


@pytest.fixture(scope="module")
def state_model():
    model = DreamerV3("MultiInputPolicy", CameraStateEnv(), seed=0, **TINY, **STATE_ONLY)
    before = {k: v.clone() for k, v in model.policy.wm.state_dict().items()}
    model.learn(STEPS)
    return model, before


def test_the_world_model_encodes_and_reconstructs_only_the_state(state_model):
    model, before = state_model
    wm = model.policy.wm
    assert wm.layout.keys == ("state",) and wm.dec_layout.keys == ("state",)
    assert wm.cnn is None and wm.cnn_dec is None
    assert wm.mlp_enc is not None and wm.mlp_dec is not None and wm.embed_dim == wm.mlp_enc.out_dim
    assert wm.mlp_dec(torch.zeros(1, wm.rssm.feat_dim)).shape == (1, 5)
    assert model._n_updates >= 2
    after = wm.state_dict()
    for prefix in ("mlp_enc.", "mlp_dec."):
        assert any(not torch.equal(before[k], after[k]) for k in after if k.startswith(prefix)), prefix


def test_replay_still_stores_the_camera_frames(state_model):
    model, _ = state_model
    batch = _batch(model)
    frames = batch["obs/camera"]
    assert frames.dtype == torch.uint8 and frames.shape == (2, 8, 3, SIZE, SIZE)  # after VecTransposeImage
    assert len(torch.unique(frames)) > 1
    wm = model.policy.wm
    assert wm.images(batch) is None and wm.vectors(batch).shape == (2, 8, 5)
    total, _, metrics = wm.loss(batch)
    assert torch.isfinite(total) and float(metrics["loss_dec"]) > 0.0


def test_the_loss_does_not_depend_on_the_camera(state_model):
    model, _ = state_model
    wm = model.policy.wm
    batch = _batch(model)
    other = dict(batch, **{"obs/camera": 255 - batch["obs/camera"]})
    with torch.no_grad():
        torch.manual_seed(0)
        a = wm.loss(batch)[0]
        torch.manual_seed(0)
        b = wm.loss(other)[0]
    assert torch.equal(a, b)


def test_predict_takes_the_full_dict_and_ignores_the_camera(state_model):
    model, _ = state_model
    env = CameraStateEnv()
    obs, _ = env.reset(seed=0)
    a1, s1 = model.predict(obs, deterministic=True)
    a2, s2 = model.predict({**obs, "camera": 255 - obs["camera"]}, deterministic=True)
    assert env.action_space.contains(int(a1))
    assert a1 == a2 and all(np.array_equal(x, y) for x, y in zip(s1, s2, strict=True))


def test_decoder_keys_default_to_the_encoder_keys():
    model = DreamerV3("MultiInputPolicy", CameraStateEnv(), seed=0, **TINY, encoder_keys="state")
    wm = model.policy.wm
    assert wm.dec_layout.keys == ("state",) and wm.cnn is None and wm.cnn_dec is None
    both = DreamerV3("MultiInputPolicy", CameraStateEnv(), seed=0, **TINY, decoder_keys="state")
    wm = both.policy.wm
    assert wm.layout.keys == ("camera", "state") and wm.cnn is not None
    assert wm.cnn_dec is None and wm.mlp_dec is not None
    both.learn(STEPS)  # the camera is encoded but not reconstructed
    assert both._n_updates >= 2


def test_channels_last_with_an_encoded_image_that_is_not_reconstructed():
    model = DreamerV3("MultiInputPolicy", CameraStateEnv(), seed=0, **TINY, decoder_keys="state",
                      channels_last=True)
    wm = model.policy.wm
    assert wm.cnn is not None and wm.cnn_dec is None
    model.learn(STEPS)
    assert model._n_updates >= 2


@pytest.mark.parametrize("field,value,says", [
    ("encoder_keys", "speed", "matches none of the observation keys ['camera', 'state']"),
    ("decoder_keys", "camera", "matches none of the encoder's keys ['state'] (encoder_keys='state'"),
])
def test_a_pattern_that_matches_no_key_is_a_one_line_error(field, value, says):
    kw = {**TINY, "encoder_keys": "state", field: value}
    with pytest.raises(ValueError) as err:
        DreamerV3("MultiInputPolicy", CameraStateEnv(), seed=0, **kw)
    message = str(err.value)
    assert "\n" not in message and f"{field}={value!r}" in message and says in message
    assert "'.*' for all" in message


def test_a_non_dict_space_has_the_single_key_obs():
    says = r"encoder_keys='state' matches none of the observation keys \['obs'\]"
    with pytest.raises(ValueError, match=says):
        DreamerV3("MlpPolicy", "CartPole-v1", seed=0, **TINY, encoder_keys="state")
    model = DreamerV3("MlpPolicy", "CartPole-v1", seed=0, **TINY, encoder_keys="obs")
    assert model.policy.wm.layout.keys == ("obs",)


def test_an_invalid_regex_is_a_one_line_error():
    with pytest.raises(ValueError) as err:
        make_config("debug", encoder_keys="state(")
    message = str(err.value)
    assert "\n" not in message and "encoder_keys='state('" in message
    assert "not a regular expression" in message and "re.fullmatch" in message


def test_old_checkpoints_without_the_fields_load_with_all_keys(state_model, tmp_path):
    model, _ = state_model
    path = tmp_path / "m.pt"
    model.save(path)
    loaded = DreamerV3.load(path)
    assert loaded.cfg.encoder_keys == "state" and loaded.policy.wm.cnn is None
    # a checkpoint of a model on all keys, written before the fields existed
    full = DreamerV3("MultiInputPolicy", CameraStateEnv(), seed=0, **TINY)
    full.save(path)
    data = torch.load(path, weights_only=True)  # format 3: tensors and plain data only
    for key in ("encoder_keys", "decoder_keys"):
        del data["config"][key]
    torch.save(data, path)
    old = DreamerV3.load(path)
    assert old.cfg.encoder_keys == ".*" and old.cfg.decoder_keys == ".*"
    assert old.policy.wm.layout.keys == ("camera", "state") and old.policy.wm.cnn is not None


def test_sem_adv_aux_on_the_state_takes_its_semantic_targets_from_the_camera(recording_clip):
    env = town_env()
    # every Town05 frame is new to OpenCLIP (several frames/s on a CPU core): 8 prefill steps, 4 updates
    model = SemAdvAux("MultiInputPolicy", env, seed=0, **{**TINY, "prefill": 8}, **AUX_TINY, **STATE_ONLY)
    wm, aux = model.policy.wm, model.auxiliaries
    assert wm.cnn is None and wm.cnn_dec is None and aux.clip_key == "camera"
    assert encoder_embed_dim(model.observation_space, model.cfg) == wm.embed_dim == wm.mlp_enc.out_dim
    clip = aux._embedder = recording_clip
    model.learn(16)
    assert model._n_updates >= 2
    # the deferred embedding read every stored camera frame from replay, once
    frames = np.concatenate(clip.frames)
    assert frames.dtype == np.uint8 and frames.shape[1:] == (3, SIZE, SIZE)
    assert len(frames) == len(model.replay_buffer) >= 16
    data, n = model.replay_buffer.data, int(model.replay_buffer.count[0])
    assert np.array_equal(np.sort(frames.reshape(len(frames), -1), 0),
                          np.sort(data["obs/camera"][0, :n].reshape(n, -1), 0))
    stored = data["clip_embed"][0, :n].astype(np.float32)
    again = clip.inner.embed(data["obs/camera"][0, [0, n - 1]]).astype(np.float32)
    assert np.allclose(again, stored[[0, n - 1]], atol=3e-3)  # the target is the stored frame's
    batch = _batch(model)
    norms = batch["clip_embed"].float().norm(dim=-1)
    assert torch.allclose(norms, torch.ones_like(norms), atol=1e-2)
    wm.zero_grad()
    total, _, metrics = wm.loss(batch, progress=0.5)
    for key in ("aux/loss_sem", "aux/loss_adv", "loss_dec"):
        assert np.isfinite(float(metrics[key])) and float(metrics[key]) != 0.0, key
    total.backward()
    for part in (wm.mlp_enc, aux.q_heads, aux.m_ctx, aux.p_sem):
        assert sum(float(p.grad.norm()) for p in part.parameters() if p.grad is not None) > 0.0
    wm.zero_grad()
    obs, _ = env.reset(seed=1)  # the full dict, camera included
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(int(np.asarray(action).reshape(-1)[0]))
