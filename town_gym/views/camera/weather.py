"""Weather and lighting presets of the camera: the paper's ClearNoon and five shifts beside it.

A :class:`Weather` changes a town's :class:`town_gym.views.camera.style.Style` (sky, sun, light colour,
asphalt tone: :func:`apply_weather`) and switches on effects inside the camera kernel (exponential
fog, ground shadows of the structures, wet-road reflections, headlights). ``clear_noon`` changes
nothing: its frames are bit-identical to the renderer without a weather. What each preset does and
what it approximates: ``docs/weather.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from town_gym.views.camera.raster import CLASS_INDEX, SHADE_BIT
from town_gym.views.camera.shadows import shadow_mask
from town_gym.views.camera.style import RGB, Style

ROAD_LIKE = ("road", "shoulder", "parking", "bridge")
"""Ground classes that darken and reflect when wet (asphalt and concrete decks)."""
WET_REFLECTIVITY = {"road": 1.0, "shoulder": 0.9, "parking": 0.9, "bridge": 0.8, "sidewalk": 0.35,
                    "plaza": 0.35, "curb": 0.2, "broken_white": 0.5, "solid_white": 0.5,
                    "double_yellow": 0.5, "solid_yellow": 0.5, "broken_yellow": 0.5, "stop_line": 0.5,
                    "crosswalk": 0.5}
"""Share of the mirror reflection each ground class shows when wet (0: none)."""


@dataclass(frozen=True)
class Weather:
    """A weather and lighting preset.

    Attributes:
        name: preset name (the ``env.weather`` value).
        description: one line on what it shows.
        light: colour of the light on every lit surface (ground, facades, vehicles), RGB factors.
        sun_elevation_deg: sun elevation, degrees (``None``: the style's, 65 at noon).
        sun_azimuth_deg: sun direction, degrees CCW from east (``None``: the style's).
        ambient: light on faces turned away from the sun, 0..1 (``None``: the style's).
        sky_zenith: sky colour straight up (``None``: the style's).
        sky_horizon: sky colour at the horizon (``None``: the style's).
        haze_color: colour distant things fade to (``None``: the style's).
        haze_distance: distance of half haze, m (``None``: the camera config's ``haze_distance``).
        fog_density: exponential fog, 1/m: a surface ``d`` m away keeps ``exp(-fog_density * d)``
            of its colour and takes the rest from ``haze_color`` (0: no fog).
        road_darkening: colour factor of the ``ROAD_LIKE`` classes (wet asphalt is darker), 0..1.
        wetness: strength of the mirror reflection on wet ground (sky and structures), 0..1,
            times a Fresnel factor of the viewing angle and the class's ``WET_REFLECTIVITY``.
        shadow_strength: darkening of ground in the shadow of a structure, 0..1 (0: no shadows).
        night_light: light colour at night outside the headlights, RGB factors (``None``: day;
            the kernel then lights ground, walls and vehicles with the ego's headlights).
        headlight_range: distance at which the headlights' light falls to half, m.
        headlight_half_angle_deg: half opening angle of the headlight cone, degrees.
        lit_windows: share of building windows lit at night, 0..1.
    """

    name: str
    description: str
    light: tuple[float, float, float] = (1.0, 1.0, 1.0)
    sun_elevation_deg: float | None = None
    sun_azimuth_deg: float | None = None
    ambient: float | None = None
    sky_zenith: RGB | None = None
    sky_horizon: RGB | None = None
    haze_color: RGB | None = None
    haze_distance: float | None = None
    fog_density: float = 0.0
    road_darkening: float = 1.0
    wetness: float = 0.0
    shadow_strength: float = 0.0
    night_light: tuple[float, float, float] | None = None
    headlight_range: float = 22.0
    headlight_half_angle_deg: float = 28.0
    lit_windows: float = 0.0


WEATHERS: dict[str, Weather] = {
    w.name: w
    for w in (
        Weather("clear_noon", "the paper's ClearNoon: high sun, blue sky, faint haze; the town styles as is"),
        Weather(
            "cloudy",
            "overcast: grey sky, flat diffuse light without a sun direction, more haze",
            light=(0.84, 0.85, 0.88),
            ambient=0.85,
            sky_zenith=(128, 134, 144),
            sky_horizon=(176, 180, 186),
            haze_color=(170, 174, 180),
            haze_distance=450.0,
        ),
        Weather(
            "wet",
            "after rain under an overcast sky: dark wet asphalt that mirrors the sky and the buildings",
            light=(0.74, 0.76, 0.8),
            ambient=0.8,
            sky_zenith=(104, 110, 122),
            sky_horizon=(160, 166, 174),
            haze_color=(150, 156, 164),
            haze_distance=350.0,
            road_darkening=0.55,
            wetness=0.75,
        ),
        Weather(
            "sunset",
            "low sun in the west: warm light, long shadows, glowing horizon, dim faces away from the sun",
            light=(1.0, 0.78, 0.56),
            sun_elevation_deg=9.0,
            sun_azimuth_deg=190.0,
            ambient=0.4,
            sky_zenith=(62, 84, 150),
            sky_horizon=(246, 168, 104),
            haze_color=(226, 168, 128),
            haze_distance=700.0,
            shadow_strength=0.55,
        ),
        Weather(
            "fog",
            "dense fog: colours fade exponentially with distance to a grey-white fog colour",
            light=(0.88, 0.89, 0.9),
            ambient=0.85,
            sky_zenith=(190, 192, 196),
            sky_horizon=(200, 202, 204),
            haze_color=(198, 200, 203),
            fog_density=0.035,
        ),
        Weather(
            "night",
            "night: dark blue ambient light, the ego's headlights light the road ahead, some lit windows",
            sky_zenith=(6, 8, 18),
            sky_horizon=(22, 26, 40),
            haze_color=(10, 12, 20),
            haze_distance=260.0,
            night_light=(0.07, 0.08, 0.12),
            lit_windows=0.3,
        ),
    )
}
"""The presets by name; ``env.weather`` picks one (default ``clear_noon``)."""


RANDOM_WEATHER = "random"
"""``env.weather`` value that draws one preset per episode (uniformly, from the reset seed)."""


def check_weather(name: object) -> str:
    """``name`` if it is a preset or ``RANDOM_WEATHER``.

    Raises:
        ValueError: one line naming the unknown value and listing the valid ones.
    """
    if not isinstance(name, str) or (name not in WEATHERS and name != RANDOM_WEATHER):
        raise ValueError(
            f"unknown weather {name!r}; valid weathers: {', '.join(WEATHERS)}, "
            f"or {RANDOM_WEATHER!r} (one per episode)"
        )
    return name


def get_weather(name: str) -> Weather:
    """The preset called ``name``.

    Raises:
        ValueError: one line naming the unknown value and listing the valid ones.
    """
    if name not in WEATHERS:
        raise ValueError(f"unknown weather {name!r}; valid weathers: {', '.join(WEATHERS)}")
    return WEATHERS[name]


def _scale(c: RGB, f: tuple[float, float, float] | float) -> RGB:
    out = np.clip(np.asarray(c, dtype=np.float64) * np.asarray(f, dtype=np.float64), 0.0, 255.0)
    return tuple(int(round(v)) for v in out)  # type: ignore[return-value]


def apply_weather(style: Style, weather: Weather) -> Style:
    """The style under ``weather``: light colour, sun, sky, haze and asphalt tone.

    The kernel effects (fog, shadows, reflections, headlights) are read from the weather itself by
    :class:`town_gym.views.camera.renderer.CameraRenderer`. ``clear_noon`` returns ``style`` itself.
    """
    if weather == WEATHERS["clear_noon"]:
        return style
    light = weather.light

    def lit(c: RGB) -> RGB:
        return _scale(c, light)

    ground = tuple(
        (k, lit(_scale(c, weather.road_darkening) if k in ROAD_LIKE else c)) for k, c in style.ground
    )
    return replace(
        style,
        ground=ground,
        structures=tuple((k, lit(c)) for k, c in style.structures),
        building_colors=tuple(lit(c) for c in style.building_colors),
        window_color=lit(style.window_color),
        ceiling_color=lit(style.ceiling_color),
        vehicle_colors=tuple(lit(c) for c in style.vehicle_colors),
        sky_zenith=weather.sky_zenith or style.sky_zenith,
        sky_horizon=weather.sky_horizon or style.sky_horizon,
        haze_color=weather.haze_color or style.haze_color,
        sun_elevation_deg=style.sun_elevation_deg if weather.sun_elevation_deg is None
        else weather.sun_elevation_deg,
        sun_azimuth_deg=style.sun_azimuth_deg if weather.sun_azimuth_deg is None else weather.sun_azimuth_deg,
        ambient=style.ambient if weather.ambient is None else weather.ambient,
    )


# kernel effects switched on by a weather or a style (bits of the kernel's ``fx_on``; 0: ClearNoon)
FX_FOG, FX_NIGHT, FX_WET, FX_SHADOW, FX_TEXTURE = 1, 2, 4, 8, 16
FOG_LAYER = 120.0  # m, thickness of the fog layer the sky is seen through
HEADLIGHT_COLOR = (1.0, 0.95, 0.84)  # warm white, factor of the day colour at full beam
LIT_WINDOW_COLOR = (250.0, 206.0, 132.0)


@dataclass(frozen=True)
class KernelEffects:
    """The arrays and switches one weather and style give the camera kernel (see ``renderer``).

    Attributes:
        fx_on: ``FX_*`` bits of the effects that are on.
        haze_distance: distance of half haze, m (0: none).
        fog_density: exponential fog, 1/m.
        ground_haze: ``(h, w)`` haze-and-fog share of each ground ray's colour (0..1).
        sky: ``(h, w, 3)`` uint8 sky colour of each ray.
        rayfx: ``(h, w, 6)`` float32 per ray: headlight cone factor for walls, headlight gain on
            its ground point, wet-mirror share (Fresnel x wetness), mirrored sky colour RGB.
        wet_cls: ``(256,)`` wet reflectivity of each raster value.
        night_col: light colour at night (RGB factors; ones by day).
        head_col: headlight colour (RGB factors).
        head_d0: headlight range, m.
        shadow: ground shadow mask (``None``: no shadows) and its strength.
        lit_win: share of lit windows at night.
        tex_amp: ``(256,)`` texture amplitude of each raster value.
        tex_inv: 1 / texture cell size, 1/m.
        tex_fade: ``(levels,)`` texture amplitude factor of each mip level.
    """

    fx_on: int
    haze_distance: float
    fog_density: float
    ground_haze: np.ndarray
    sky: np.ndarray
    rayfx: np.ndarray
    wet_cls: np.ndarray
    night_col: np.ndarray
    head_col: np.ndarray
    head_d0: float
    shadow: Any
    shadow_strength: float
    lit_win: float
    tex_amp: np.ndarray
    tex_inv: float
    tex_fade: np.ndarray


def sky_colors(style: Style, slope: np.ndarray) -> np.ndarray:
    """Float sky colour ``(..., 3)`` of rays of elevation slope ``slope`` (gradient horizon -> zenith)."""
    tsky = np.sqrt(np.clip(np.arctan(slope) / math.radians(50.0), 0.0, 1.0))[..., None]
    zen = np.asarray(style.sky_zenith, dtype=np.float32)
    hor = np.asarray(style.sky_horizon, dtype=np.float32)
    return hor + (zen - hor) * tsky


def kernel_effects(weather: Weather, style: Style, cfg: Any, town: Any, scene: Any, rays: dict,
                   levels: int, resolution: float) -> KernelEffects:
    """Per-ray arrays and switches of ``weather`` under ``style`` for a camera's rays.

    Args:
        weather: the preset.
        style: the episode's style (after :func:`apply_weather`).
        cfg: the camera config (``haze_distance``, ``z``).
        town: the town (for the shadow mask).
        scene: its packed prisms (``renderer.SceneGeometry``).
        rays: per-ray ``hf``, ``hl`` (horizontal direction, forward and left), ``slope`` (vertical
            slope) and ``tg`` (horizontal distance to the ground, inf above the horizon).
        levels: mip levels of the raster.
        resolution: raster level-0 texel size, m.
    """
    hf, hl, slope, tg = rays["hf"], rays["hl"], rays["slope"], rays["tg"]
    finite = np.isfinite(tg)
    haze_d = cfg.haze_distance if weather.haze_distance is None else weather.haze_distance
    r3 = np.where(finite, tg, 0.0) * np.sqrt(1.0 + slope**2)
    hz = r3 / (r3 + haze_d) if haze_d > 0 else np.zeros_like(r3)
    sky = sky_colors(style, slope)
    fx_on = 0
    if weather.fog_density > 0.0:
        fx_on |= FX_FOG
        hz = 1.0 - (1.0 - hz) * np.exp(-weather.fog_density * r3)
        path = FOG_LAYER / np.maximum(np.sin(np.arctan(np.maximum(slope, 0.0))), 1e-3)
        fsky = (1.0 - np.exp(-weather.fog_density * path))[..., None]
        sky = sky + (np.asarray(style.haze_color, dtype=np.float32) - sky) * fsky
    rayfx = np.zeros(hf.shape + (6,), dtype=np.float32)
    night_col = np.ones(3, dtype=np.float32)
    if weather.night_light is not None:
        fx_on |= FX_NIGHT
        night_col = np.asarray(weather.night_light, dtype=np.float32)
        half = math.radians(weather.headlight_half_angle_deg)
        cone = np.exp(-2.0 * (np.arctan2(np.abs(hl), hf) / half) ** 2)
        # lamps aim at the road: rays above the horizon get less of the beam
        rayfx[..., 0] = cone * np.exp(-((np.maximum(slope - 0.05, 0.0) / 0.15) ** 2))
        d = np.where(finite, tg, np.inf)
        gain = cone / (1.0 + (d / weather.headlight_range) ** 2)
        rayfx[..., 1] = np.where(finite & (d > 1.0), gain, 0.0)
    wet_cls = np.zeros(256, dtype=np.float32)
    if weather.wetness > 0.0:
        fx_on |= FX_WET
        for name, v in WET_REFLECTIVITY.items():
            wet_cls[CLASS_INDEX[name]] = wet_cls[CLASS_INDEX[name] | SHADE_BIT] = v
        cos_i = np.abs(slope) / np.sqrt(1.0 + slope**2)
        fresnel = 0.02 + 0.98 * (1.0 - cos_i) ** 5  # Schlick, water on asphalt
        rayfx[..., 2] = np.where(finite, weather.wetness * fresnel, 0.0)
        rayfx[..., 3:6] = sky_colors(style, -slope)
    shadow = None
    if weather.shadow_strength > 0.0:
        fx_on |= FX_SHADOW
        shadow = shadow_mask(town, scene, style.sun_azimuth_deg, style.sun_elevation_deg)
    tex_amp = style.texture_amplitudes()
    texel = resolution * 2.0 ** np.arange(levels)
    tex_fade = np.clip(1.0 - texel / (2.0 * style.texture_scale), 0.0, 1.0).astype(np.float32)
    if np.any(tex_amp > 0.0):
        fx_on |= FX_TEXTURE
    return KernelEffects(
        fx_on=fx_on,
        haze_distance=float(haze_d),
        fog_density=float(weather.fog_density),
        ground_haze=hz.astype(np.float32),
        sky=np.ascontiguousarray(np.round(sky).astype(np.uint8)),
        rayfx=np.ascontiguousarray(rayfx),
        wet_cls=wet_cls,
        night_col=night_col,
        head_col=np.asarray(HEADLIGHT_COLOR, dtype=np.float32),
        head_d0=float(weather.headlight_range),
        shadow=shadow,
        shadow_strength=float(weather.shadow_strength),
        lit_win=float(weather.lit_windows),
        tex_amp=tex_amp,
        tex_inv=1.0 / style.texture_scale,
        tex_fade=tex_fade,
    )
