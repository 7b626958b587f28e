"""Image augmentation of the encoder input (the paper's Dreamer-Aug).

Brightness, contrast and gamma factors and the blur decision are drawn once per sequence (a
camera's appearance is consistent within a replayed chunk); noise is drawn per pixel. The decoder
target and the replay contents stay unaugmented.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

__all__ = ["augment_images"]

_BLUR = torch.tensor([1.0, 2.0, 1.0]) / 4.0  # 3x3 binomial (Gaussian, sigma about 0.7 px) kernel


def augment_images(
    x: torch.Tensor,
    brightness: float,
    contrast: float,
    gamma: float,
    blur_prob: float,
    noise_std: float,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """Augment a batch of image sequences.

    Args:
        x: Images (B, T, C, H, W) with pixel values in [0, 1].
        brightness: Brightness factor range: pixels times U(1 - b, 1 + b).
        contrast: Contrast factor range: (x - mean) times U(1 - c, 1 + c) plus mean, per image.
        gamma: Gamma range: x ** U(1 - g, 1 + g).
        blur_prob: Probability per sequence of a 3 x 3 Gaussian blur.
        noise_std: Std of additive Gaussian noise (pixel scale [0, 1]).
        generator: Random generator (defaults to torch's global one).

    Returns:
        Augmented images of the same shape, clipped to [0, 1].
    """
    B, T, C, H, W = x.shape
    dev, dt = x.device, x.dtype

    def uniform(width: float) -> torch.Tensor:
        r = torch.rand(B, 1, 1, 1, 1, device=dev, dtype=dt, generator=generator)
        return 1.0 + width * (2.0 * r - 1.0)

    x = x * uniform(brightness)
    mean = x.mean((2, 3, 4), keepdim=True)
    x = (x - mean) * uniform(contrast) + mean
    x = x.clamp(0.0, 1.0) ** uniform(gamma)
    if blur_prob > 0:
        pick = torch.rand(B, device=dev, generator=generator) < blur_prob
        if bool(pick.any()):
            k = _BLUR.to(dev, dt)
            kernel = (k[:, None] * k[None, :]).expand(C, 1, 3, 3)
            sel = x[pick].reshape(-1, C, H, W)
            blurred = F.conv2d(F.pad(sel, (1, 1, 1, 1), mode="replicate"), kernel, groups=C)
            x = x.clone()
            x[pick] = blurred.reshape(-1, T, C, H, W)
    if noise_std > 0:
        x = x + noise_std * torch.randn(x.shape, device=dev, dtype=dt, generator=generator)
    return x.clamp(0.0, 1.0)
