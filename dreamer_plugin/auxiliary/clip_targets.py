"""Frozen OpenCLIP image embeddings: the semantic rollout's targets ``v_t``.

The paper's target is OpenCLIP ``ViT-B-32`` with the pretrained tag ``laion2b_s34b_b79k``. Each
camera frame is converted to a PIL image, passed through the *evaluation* preprocessing that
``open_clip.create_model_and_transforms`` returns (RGB conversion, bicubic resize of the shortest
side to 224, centre crop 224 x 224, tensor conversion, CLIP mean/std normalisation), encoded by
the image tower, L2-normalised and stored in replay as float16 (512 values per step).

**Which frame is embedded.** The 128 x 128 uint8 RGB observation the agent itself sees (the
``camera`` observation of ``town_gym``), upsampled to 224 x 224 by the preprocessing. The paper
renders at 512 x 512 and downsamples to 128 x 128 for the agent; it does not say which of the two
it embeds. Embedding the agent's own frame needs no second render and keeps the target a
function of the stored observation.

**Weights.** OpenCLIP would download the tag's weights from the Hugging Face hub; this module
never lets it. The weights come from, in this order:

1. a checkpoint file: the ``weights`` argument or the environment variable
   ``TOWN_GYM_OPENCLIP_WEIGHTS`` (``open_clip_model.safetensors`` or
   ``open_clip_pytorch_model.bin`` of ``laion/CLIP-ViT-B-32-laion2B-s34B-b79K``);
2. a cache folder: the ``cache_dir`` argument or ``TOWN_GYM_OPENCLIP_CACHE``, holding either
   one of those two files directly or a Hugging Face hub cache (as written by
   ``huggingface-cli download laion/CLIP-ViT-B-32-laion2B-s34B-b79K --cache-dir DIR``).

When neither gives a file, :class:`OpenClipWeightsNotFound` says how to provide one. Tests and
offline smoke runs pass ``pretrained=None``: a randomly initialised ``ViT-B-32`` of the same
architecture through the same code (preprocessing, batching, normalisation, storage).

OpenCLIP never receives a gradient: it runs under ``torch.inference_mode`` with frozen
parameters, is not a submodule of the agent (so it is neither optimised nor saved in its
checkpoints), and its output enters replay as a float16 array.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

__all__ = [
    "MODEL_NAME",
    "PRETRAINED_TAG",
    "HF_REPO",
    "EMBED_DIM",
    "ENV_WEIGHTS",
    "ENV_CACHE",
    "OpenClipWeightsNotFound",
    "resolve_openclip_weights",
    "OpenClipEmbedder",
]

MODEL_NAME = "ViT-B-32"
PRETRAINED_TAG = "laion2b_s34b_b79k"
HF_REPO = "laion/CLIP-ViT-B-32-laion2B-s34B-b79K"
EMBED_DIM = 512
ENV_WEIGHTS = "TOWN_GYM_OPENCLIP_WEIGHTS"
ENV_CACHE = "TOWN_GYM_OPENCLIP_CACHE"
_WEIGHT_FILES = ("open_clip_model.safetensors", "open_clip_pytorch_model.bin")


class OpenClipWeightsNotFound(FileNotFoundError):
    """The OpenCLIP checkpoint could not be found locally (it is never downloaded)."""


def _how_to() -> str:
    return (
        f"Provide the OpenCLIP {MODEL_NAME} '{PRETRAINED_TAG}' weights locally: either set "
        f"{ENV_WEIGHTS}=/path/to/open_clip_model.safetensors (or open_clip_pytorch_model.bin) from the "
        f"Hugging Face repository {HF_REPO}, or set {ENV_CACHE}=/path/to/folder holding that file or a "
        f"Hugging Face hub cache of the repository (`huggingface-cli download {HF_REPO} "
        f"--cache-dir /path/to/folder` on a machine with internet). The same paths can be passed as "
        f"`clip_weights=` / `clip_cache_dir=`. For an offline smoke run without semantic meaning, use "
        f"`clip_pretrained=None` (a randomly initialised {MODEL_NAME})."
    )


def resolve_openclip_weights(weights: str | os.PathLike | None = None,
                             cache_dir: str | os.PathLike | None = None) -> Path:
    """Find the local OpenCLIP checkpoint file, never downloading it.

    Args:
        weights: Checkpoint file; defaults to ``$TOWN_GYM_OPENCLIP_WEIGHTS``.
        cache_dir: Folder with the checkpoint file or a Hugging Face hub cache; defaults to
            ``$TOWN_GYM_OPENCLIP_CACHE``.

    Returns:
        Path of an existing checkpoint file.

    Raises:
        OpenClipWeightsNotFound: If no file is found; the message says how to provide one.
    """
    weights = weights if weights is not None else os.environ.get(ENV_WEIGHTS) or None
    if weights is not None:
        path = Path(weights).expanduser()
        if path.is_file():
            return path
        raise OpenClipWeightsNotFound(f"OpenCLIP weights file {str(path)!r} does not exist. " + _how_to())
    cache_dir = cache_dir if cache_dir is not None else os.environ.get(ENV_CACHE) or None
    if cache_dir is not None:
        folder = Path(cache_dir).expanduser()
        if not folder.is_dir():
            raise OpenClipWeightsNotFound(
                f"OpenCLIP cache folder {str(folder)!r} does not exist. " + _how_to())
        for name in _WEIGHT_FILES:
            if (folder / name).is_file():
                return folder / name
        from huggingface_hub import try_to_load_from_cache

        for name in _WEIGHT_FILES:
            hit = try_to_load_from_cache(HF_REPO, name, cache_dir=str(folder))
            if isinstance(hit, str) and Path(hit).is_file():
                return Path(hit)
        raise OpenClipWeightsNotFound(
            f"OpenCLIP cache folder {str(folder)!r} holds neither {' nor '.join(_WEIGHT_FILES)} nor a hub "
            f"cache of {HF_REPO}. " + _how_to())
    raise OpenClipWeightsNotFound("No OpenCLIP weights configured. " + _how_to())


class OpenClipEmbedder:
    """Frozen OpenCLIP image encoder producing unit-norm float16 embeddings.

    Args:
        pretrained: The pretrained tag (``"laion2b_s34b_b79k"``, whose weights are looked up
            locally by :func:`resolve_openclip_weights`), or ``None`` for a randomly initialised
            model of the same architecture (tests, offline smoke runs).
        weights: Checkpoint file (see :func:`resolve_openclip_weights`).
        cache_dir: Folder with the checkpoint (see :func:`resolve_openclip_weights`).
        device: Torch device for the encoder (``"cpu"``, ``"cuda"``).
        batch_size: Frames per forward pass.
        model_name: OpenCLIP architecture; the paper uses ``ViT-B-32``.

    Raises:
        OpenClipWeightsNotFound: If ``pretrained`` is a tag and no local weights are found.
    """

    def __init__(self, pretrained: str | None = PRETRAINED_TAG, weights: str | os.PathLike | None = None,
                 cache_dir: str | os.PathLike | None = None, device: str | torch.device = "cpu",
                 batch_size: int = 64, model_name: str = MODEL_NAME):
        import open_clip
        from open_clip.pretrained import get_pretrained_cfg

        if int(batch_size) < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size!r}")
        self.model_name, self.pretrained = model_name, pretrained
        self.batch_size = int(batch_size)
        self.device = torch.device(device)
        if pretrained is None:
            self.checkpoint: Path | None = None
            model, _, preprocess = open_clip.create_model_and_transforms(
                model_name, pretrained=None, device=self.device)
        else:
            cfg = get_pretrained_cfg(model_name, pretrained)
            if not cfg:
                raise ValueError(f"{pretrained!r} is not an OpenCLIP pretrained tag of {model_name}; "
                                 f"the paper uses {PRETRAINED_TAG!r}")
            self.checkpoint = resolve_openclip_weights(weights, cache_dir)
            # A file path as `pretrained` loads the file and nothing else (no hub access); the tag's
            # preprocessing settings are passed explicitly so they match the tag's own.
            model, _, preprocess = open_clip.create_model_and_transforms(
                model_name, pretrained=str(self.checkpoint), device=self.device,
                image_mean=cfg.get("mean"), image_std=cfg.get("std"),
                image_interpolation=cfg.get("interpolation"), image_resize_mode=cfg.get("resize_mode"))
        model.eval()
        model.requires_grad_(False)
        self.model = model
        self.preprocess = preprocess
        self.embed_dim = int(model.visual.output_dim)

    def parameters(self):
        """The encoder's parameters (all frozen)."""
        return self.model.parameters()

    def preprocess_frames(self, frames: np.ndarray | Sequence[np.ndarray]) -> torch.Tensor:
        """Apply the OpenCLIP evaluation preprocessing to uint8 RGB frames via PIL.

        Args:
            frames: ``(N, H, W, 3)`` or ``(N, 3, H, W)`` uint8 array, or a sequence of frames.

        Returns:
            ``(N, 3, 224, 224)`` float tensor on the encoder's device.
        """
        from PIL import Image

        array = np.asarray(frames)
        if array.ndim == 3:
            array = array[None]
        if array.ndim != 4 or array.dtype != np.uint8:
            raise ValueError(f"frames must be uint8 of shape (N, H, W, 3) or (N, 3, H, W), got "
                             f"{array.dtype} {array.shape}")
        if array.shape[-1] != 3 and array.shape[1] == 3:
            array = np.ascontiguousarray(array.transpose(0, 2, 3, 1))
        if array.shape[-1] != 3:
            raise ValueError(f"frames must be RGB with 3 channels, got shape {array.shape}")
        return torch.stack([self.preprocess(Image.fromarray(frame)) for frame in array]).to(
            self.device)

    def embed(self, frames: np.ndarray | Sequence[np.ndarray]) -> np.ndarray:
        """Embed frames in batches of ``batch_size``.

        Args:
            frames: uint8 RGB frames, see :meth:`preprocess_frames`.

        Returns:
            ``(N, 512)`` float16 unit-norm embeddings (one row per frame).
        """
        array = np.asarray(frames)
        if array.ndim == 3:
            array = array[None]
        out = np.empty((len(array), self.embed_dim), dtype=np.float16)
        with torch.inference_mode():
            for start in range(0, len(array), self.batch_size):
                chunk = self.preprocess_frames(array[start:start + self.batch_size])
                feats = self.model.encode_image(chunk, normalize=True)
                out[start:start + len(chunk)] = feats.float().cpu().numpy().astype(np.float16)
        return out
