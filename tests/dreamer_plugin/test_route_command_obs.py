"""DreamerV3 on town_gym's camera with route commands: a Dict of the image and the command vector.

``env.route_commands`` turns the camera observation into ``Dict(camera=uint8 image,
command=5 floats)`` (town_gym.routes.commands). The world model must encode and reconstruct both
keys; the paper's auxiliaries must embed the camera key for their OpenCLIP targets and train
beside the extra vector key. Tiny sizes, a few env steps, a few learner updates.
"""

import gymnasium as gym
import numpy as np
import pytest
import torch

import town_gym  # noqa: F401  (registers the ids)
from dreamer_plugin.variants import DreamerStd, SemAdvAux
from town_gym.routes.commands import COMMAND_FIELDS, COMMAND_KEY, COMMANDS

SIZE = 32  # px: the CLI's debug camera
ENV_KW = dict(observation="camera", route_commands=True, camera={"width": SIZE, "height": SIZE}, max_steps=40)
TINY = dict(size="debug", deter=32, hidden=32, units=32, stoch=4, classes=4, mlp_layers=1, head_layers=1,
            cnn_depth=4, batch_size=2, batch_length=8, prefill=24, train_ratio=8)
AUX_TINY = dict(sem_dim=16, ctx_dim=16, aux_hidden=16, adv_hidden=16, clip_pretrained=None,
                clip_batch_size=16)
STEPS = 40  # 24 prefill steps, then 16 steps at 8 replayed steps each: 8 updates of 2 x 8


def command_env():
    return gym.make("TownGym/SourceTowns-v0", **ENV_KW)


def _batch(model):
    cfg = model.cfg
    return model._batch_to_device(model.replay_buffer.sample(cfg.batch_size, cfg.batch_length))


def _grad_norm(module):
    return sum(float(p.grad.norm()) for p in module.parameters() if p.grad is not None)


def test_the_env_observation_is_a_dict_of_camera_and_command():
    space = command_env().observation_space
    assert isinstance(space, gym.spaces.Dict) and list(space.spaces) == ["camera", COMMAND_KEY]
    assert space["camera"].shape == (SIZE, SIZE, 3) and space["camera"].dtype == np.uint8
    assert space[COMMAND_KEY].shape == (len(COMMAND_FIELDS),)


@pytest.fixture(scope="module")
def std_model():
    model = DreamerStd("MultiInputPolicy", command_env(), seed=0, **TINY)
    before = {k: v.clone() for k, v in model.policy.wm.state_dict().items()}
    model.learn(STEPS)
    return model, before


def test_world_model_has_an_encoder_and_a_decoder_per_key(std_model):
    model, _ = std_model
    wm = model.policy.wm
    lay = wm.layout
    assert lay.image_keys == ("camera",) and lay.vector_keys == (COMMAND_KEY,)
    assert lay.vector_dims == (len(COMMAND_FIELDS),) and lay.image_shape == (3, SIZE, SIZE)
    assert wm.cnn is not None and wm.mlp_enc is not None and wm.cnn_dec is not None
    assert wm.embed_dim == wm.cnn.out_dim + wm.mlp_enc.out_dim
    feat = torch.zeros(1, wm.rssm.feat_dim)
    assert wm.mlp_dec(feat).shape == (1, len(COMMAND_FIELDS))  # the command is reconstructed
    assert wm.cnn_dec(feat).shape[-3:] == (3, SIZE, SIZE)      # and so is the image


def test_replay_stores_the_env_commands(std_model):
    model, _ = std_model
    batch = _batch(model)
    cmd = batch[f"obs/{COMMAND_KEY}"]
    assert cmd.shape == (2, 8, len(COMMAND_FIELDS)) and cmd.dtype == torch.float32
    one_hot = cmd[..., : len(COMMANDS)]
    assert torch.equal(one_hot.sum(-1), torch.ones(2, 8))  # one command per step
    assert bool((cmd[..., -1] >= 0).all()) and float(cmd[..., -1].max()) > 1.0  # a distance in m
    assert batch["obs/camera"].dtype == torch.uint8


def test_the_embedding_reads_both_keys(std_model):
    model, _ = std_model
    wm = model.policy.wm
    batch = _batch(model)
    images, vectors = wm.images(batch), wm.vectors(batch)
    with torch.no_grad():
        base = wm.encode(images, vectors)
        other = vectors.clone()
        other[..., : len(COMMANDS)] = other[..., : len(COMMANDS)].roll(1, dims=-1)  # another command
        moved_cmd = wm.encode(images, other)
        moved_img = wm.encode(1.0 - images, vectors)
    n_img = wm.cnn.out_dim
    # the command moves only the vector part of e_t, the image only the image part
    assert torch.equal(moved_cmd[..., :n_img], base[..., :n_img])
    assert not torch.allclose(moved_cmd[..., n_img:], base[..., n_img:])
    assert torch.equal(moved_img[..., n_img:], base[..., n_img:])
    assert not torch.allclose(moved_img[..., :n_img], base[..., :n_img])


def test_learner_updates_train_both_encoders_and_decoders(std_model):
    model, before = std_model
    wm = model.policy.wm
    assert model._n_updates >= 2
    after = wm.state_dict()
    for prefix in ("cnn.", "mlp_enc.", "cnn_dec.", "mlp_dec."):
        keys = [k for k in after if k.startswith(prefix)]
        assert keys and any(not torch.equal(before[k], after[k]) for k in keys), prefix
    wm.zero_grad()
    total, _, metrics = wm.loss(_batch(model))
    assert torch.isfinite(total) and float(metrics["loss_dec"]) > 0.0
    total.backward()
    for part in (wm.cnn, wm.mlp_enc, wm.cnn_dec, wm.mlp_dec):
        assert _grad_norm(part) > 0.0
    wm.zero_grad()


def test_policy_acts_on_dict_observations(std_model):
    model, _ = std_model
    env = command_env()
    obs, _ = env.reset(seed=3)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(int(np.asarray(action).reshape(-1)[0]))


def test_sem_adv_aux_embeds_the_camera_key_and_trains_beside_the_command(recording_clip):
    model = SemAdvAux("MultiInputPolicy", command_env(), seed=0, **TINY, **AUX_TINY)
    aux = model.auxiliaries
    assert aux is not None and aux.clip_key == "camera"
    clip = aux._embedder = recording_clip
    model.learn(STEPS)
    assert model._n_updates >= 2
    calls = [(f.shape, f.dtype) for f in clip.frames]
    assert calls and all(
        dtype == np.uint8 and len(shape) == 4 and shape[1:] in ((SIZE, SIZE, 3), (3, SIZE, SIZE))
        for shape, dtype in calls
    ), calls
    # every stored frame once (an episode's end stores its last frame as a step of its own)
    assert sum(shape[0] for shape, _ in calls) == len(model.replay_buffer) >= STEPS
    batch = _batch(model)
    norms = batch["clip_embed"].float().norm(dim=-1)
    assert torch.allclose(norms, torch.ones_like(norms), atol=1e-2)  # every replayed step has a target
    assert set(batch["town_label"].unique().tolist()) <= {0, 1} and bool((batch["town_mask"] == 1).all())
    wm = model.policy.wm
    wm.zero_grad()
    total, _, metrics = wm.loss(batch, progress=0.5)
    for key in ("aux/loss_sem", "aux/loss_adv", "loss_dec"):
        assert np.isfinite(float(metrics[key])) and float(metrics[key]) != 0.0, key
    total.backward()
    for part in (wm.mlp_enc, wm.mlp_dec, aux.q_heads, aux.adversary, aux.p_sem):
        assert _grad_norm(part) > 0.0
    wm.zero_grad()
