"""Camera and bird's-eye-view configuration.

The defaults are the paper's front camera: mounted 1.5 m ahead of the car's centre and 1.6 m
above the ground, pitched 5 degrees down, 110 degrees horizontal field of view, 128 x 128 pixels.
The paper renders 512 x 512 and downsamples to 128 x 128. Here the ground is sampled from a
mip-mapped raster at the level that matches each pixel's ground footprint, which is the filtering
a downsample does, so one ray per pixel (``supersample=1``, the default, about 3x faster) gives a
stable image; ``supersample=n`` renders ``n x n`` rays per pixel and averages them, which also
smooths the edges of walls and vehicles (``supersample=4`` is the paper's 512 -> 128).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any


@dataclass(frozen=True)
class CameraConfig:
    """Front camera, town raster and bird's-eye-view settings.

    Attributes:
        x: mount position forward of the car's bounding-box centre, m.
        y: mount position to the left of the car's centre line, m.
        z: mount height above the ground, m.
        pitch_deg: pitch, degrees; negative looks down.
        hfov_deg: horizontal field of view, degrees (0 < hfov < 180).
        width: image width, pixels.
        height: image height, pixels. The vertical field of view follows from the aspect ratio
            (square pixels): ``vfov = 2 * atan((height / 2) / f)`` with ``f = (width / 2) / tan(hfov / 2)``.
        supersample: rays per output pixel along each axis (1: one ray at the pixel centre;
            2: a 2 x 2 grid, averaged). Higher gives smoother edges and costs about n^2 times
            the render time.
        mip_bias: added to the mip level chosen from the ground footprint of a ray, in octaves
            (positive: blurrier, negative: sharper and more aliasing).
        max_distance: farthest distance at which vertical structures are drawn, m (horizontal);
            they fade into the haze colour over its last 30 %. Ground is drawn to the horizon.
            At 128 px a 20 m facade 150 m away is 6 px tall; farther costs time for little.
        haze_distance: distance at which the colour is half way to the haze colour, m; 0 turns
            haze off. ClearNoon has very little haze: the default is large.
        raster_resolution: ground raster resolution, m per texel (level 0 of the mip pyramid).
        randomize_style: draw a jittered variant of the town's visual style at each reset (from
            the environment's seeded generator) for appearance variation; off in the paper setup.
        style_jitter: strength of that jitter, as a fraction of the colour range (0..1).
        birdview_width: bird's-eye-view image width, pixels.
        birdview_height: bird's-eye-view image height, pixels.
        birdview_resolution: bird's-eye-view scale, m per pixel.
        birdview_ego_row: row of the ego centre as a fraction of the bird's-eye-view height from
            the top (0.5: centred; 0.7: more of the road ahead is visible).
    """

    x: float = 1.5
    y: float = 0.0
    z: float = 1.6
    pitch_deg: float = -5.0
    hfov_deg: float = 110.0
    width: int = 128
    height: int = 128
    supersample: int = 1
    mip_bias: float = 0.0
    max_distance: float = 150.0
    haze_distance: float = 1500.0
    raster_resolution: float = 0.1
    randomize_style: bool = False
    style_jitter: float = 0.15
    birdview_width: int = 128
    birdview_height: int = 128
    birdview_resolution: float = 0.4
    birdview_ego_row: float = 0.7

    def __post_init__(self) -> None:
        for f in fields(self):  # types first: a string must not reach the range checks below
            v, kind = getattr(self, f.name), f.type if isinstance(f.type, str) else f.type.__name__
            if kind == "bool":
                ok, want = isinstance(v, bool), "true or false"
            elif kind == "int":
                ok, want = isinstance(v, int) and not isinstance(v, bool), "an integer"
            else:
                ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                want = "a finite number"
            if not ok:
                raise ValueError(f"CameraConfig.{f.name} must be {want}, got {v!r}")
        checks = [
            (0.0 < self.hfov_deg < 179.0, "hfov_deg must be in (0, 179)"),
            (-89.0 < self.pitch_deg < 89.0, "pitch_deg must be in (-89, 89)"),
            (self.z > 0.0, "z (mount height, m) must be > 0"),
            (self.width >= 8 and self.height >= 8, "width and height must be >= 8 pixels"),
            (1 <= self.supersample <= 8, "supersample must be an integer in 1..8"),
            (self.max_distance > 1.0, "max_distance must be > 1 m"),
            (self.haze_distance >= 0.0, "haze_distance must be >= 0 (0 turns haze off)"),
            (0.01 <= self.raster_resolution <= 2.0, "raster_resolution must be in [0.01, 2] m/texel"),
            (0.0 <= self.style_jitter <= 1.0, "style_jitter must be in [0, 1]"),
            (self.birdview_width >= 8 and self.birdview_height >= 8, "birdview size must be >= 8 px"),
            (self.birdview_resolution > 0.0, "birdview_resolution must be > 0 m/px"),
            (0.0 <= self.birdview_ego_row <= 1.0, "birdview_ego_row must be in [0, 1]"),
        ]
        for ok, msg in checks:
            if not ok:
                raise ValueError(f"CameraConfig: {msg}")
        if self.pitch_deg + self.vfov_deg / 2.0 >= 90.0 or self.pitch_deg - self.vfov_deg / 2.0 <= -90.0:
            raise ValueError("CameraConfig: pitch_deg +- vfov/2 must stay inside (-90, 90) degrees")

    @property
    def focal(self) -> float:
        """Focal length in pixels: ``f = (width / 2) / tan(hfov / 2)``."""
        return (self.width / 2.0) / math.tan(math.radians(self.hfov_deg) / 2.0)

    @property
    def vfov_deg(self) -> float:
        """Vertical field of view in degrees, from the aspect ratio (square pixels)."""
        return math.degrees(2.0 * math.atan((self.height / 2.0) / self.focal))


def make_camera_config(**kwargs: Any) -> CameraConfig:
    """Build a :class:`CameraConfig`, rejecting unknown keys.

    Args:
        **kwargs: fields of :class:`CameraConfig`.

    Returns:
        The frozen config.

    Raises:
        ValueError: for an unknown key (the message lists the valid ones) or an invalid value.
    """
    valid = [f.name for f in fields(CameraConfig)]
    unknown = sorted(set(kwargs) - set(valid))
    if unknown:
        raise ValueError(f"unknown camera config key(s) {unknown}; valid keys: {', '.join(valid)}")
    return CameraConfig(**kwargs)
