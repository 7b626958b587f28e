"""OpenCLIP targets: the real loading code on a randomly initialised ViT-B-32, never a download."""

import numpy as np
import pytest
import torch

from dreamer_plugin.auxiliary.clip_targets import (
    ENV_CACHE,
    ENV_WEIGHTS,
    OpenClipEmbedder,
    OpenClipWeightsNotFound,
    resolve_openclip_weights,
)


@pytest.fixture(scope="module")
def embedder():
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield OpenClipEmbedder(pretrained=None, batch_size=4)
    torch.set_num_threads(old)


def _frames(n, seed=0):
    return np.random.default_rng(seed).integers(0, 256, (n, 128, 128, 3), dtype=np.uint8)


def test_random_init_vit_b32_gives_unit_norm_512_float16(embedder):
    assert embedder.model_name == "ViT-B-32" and embedder.embed_dim == 512
    frames = _frames(6)
    out = embedder.embed(frames)                      # 6 frames in batches of 4
    assert out.shape == (6, 512) and out.dtype == np.float16
    assert np.allclose(np.linalg.norm(out.astype(np.float32), axis=1), 1.0, atol=2e-3)
    # batching does not change the result, and channel-first frames give the same embedding
    single = np.concatenate([embedder.embed(f) for f in frames])
    assert np.allclose(out.astype(np.float32), single.astype(np.float32), atol=2e-3)
    chw = embedder.embed(frames.transpose(0, 3, 1, 2))
    assert np.array_equal(chw, out)
    # the evaluation preprocessing upsamples the 128 x 128 frame to the ViT's 224 x 224 input
    assert embedder.preprocess_frames(frames[:1]).shape == (1, 3, 224, 224)


def test_openclip_is_frozen_and_gets_no_gradient(embedder):
    assert all(not p.requires_grad for p in embedder.parameters())
    assert not embedder.model.training
    out = torch.from_numpy(embedder.embed(_frames(2)).astype(np.float32))
    assert not out.requires_grad and out.grad_fn is None
    assert all(p.grad is None for p in embedder.parameters())


def test_missing_weights_raise_a_clear_error_without_download(monkeypatch, tmp_path):
    monkeypatch.delenv(ENV_WEIGHTS, raising=False)
    monkeypatch.delenv(ENV_CACHE, raising=False)
    # make any hub access fail loudly: the resolver must not try one
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    with pytest.raises(OpenClipWeightsNotFound) as err:
        OpenClipEmbedder()                            # the paper's tag, no local weights
    message = str(err.value)
    assert ENV_WEIGHTS in message and ENV_CACHE in message and "laion2b_s34b_b79k" in message
    assert "pretrained=None" in message
    with pytest.raises(OpenClipWeightsNotFound, match="does not exist"):
        resolve_openclip_weights(weights=tmp_path / "nope.safetensors")
    monkeypatch.setenv(ENV_CACHE, str(tmp_path))
    with pytest.raises(OpenClipWeightsNotFound, match="holds neither"):
        resolve_openclip_weights()
    with pytest.raises(ValueError, match="not an OpenCLIP pretrained tag"):
        OpenClipEmbedder(pretrained="no_such_tag")


def test_local_checkpoint_file_and_cache_folder_are_loaded(embedder, tmp_path, monkeypatch):
    """The tag path loads a local file (here: the random model's own weights) and nothing else."""
    monkeypatch.delenv(ENV_WEIGHTS, raising=False)
    monkeypatch.delenv(ENV_CACHE, raising=False)
    path = tmp_path / "open_clip_pytorch_model.bin"
    torch.save(embedder.model.state_dict(), path)
    frames = _frames(3, seed=1)
    expect = embedder.embed(frames)
    from_file = OpenClipEmbedder(weights=path, batch_size=4)
    assert from_file.checkpoint == path
    assert np.allclose(from_file.embed(frames).astype(np.float32), expect.astype(np.float32), atol=2e-3)
    monkeypatch.setenv(ENV_CACHE, str(tmp_path))
    assert resolve_openclip_weights() == path
    monkeypatch.delenv(ENV_CACHE)
    monkeypatch.setenv(ENV_WEIGHTS, str(path))
    assert resolve_openclip_weights() == path


def test_bad_frames_are_rejected(embedder):
    with pytest.raises(ValueError, match="uint8"):
        embedder.embed(np.zeros((1, 64, 64, 3), np.float32))
    with pytest.raises(ValueError, match="RGB"):
        embedder.embed(np.zeros((1, 64, 64, 4), np.uint8))
