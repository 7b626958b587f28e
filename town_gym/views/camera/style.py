"""Per-town visual styles: palettes as data, ClearNoon-like lighting.

CARLA's towns look different from each other (asphalt tone, facades, vegetation, terrain); each
town here has a :class:`Style` of its own, and :func:`randomize_style` draws a jittered variant
for users who want appearance variation (the paper does not: its weather is fixed ClearNoon).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from town_gym.views.camera.raster import CLASS_INDEX, GROUND_CLASSES, SHADE_BIT

RGB = tuple[int, int, int]


@dataclass(frozen=True)
class Style:
    """A town's look.

    Attributes:
        name: style name (the town's).
        ground: colour of every ground class (see ``raster.GROUND_CLASSES``), RGB 0..255.
        structures: facade colour by structure kind; buildings pick among ``building_colors``.
        building_colors: facade colours that buildings draw from (deterministically per building).
        window_color: window colour on building facades.
        floor_height: storey height of the window pattern, m.
        window_spacing: horizontal window pitch, m.
        sky_zenith: sky colour straight up.
        sky_horizon: sky colour at the horizon.
        haze_color: colour distant things fade to.
        ceiling_color: underside of tunnel roofs and overpass decks.
        vehicle_colors: body colours of other vehicles, drawn in turn.
        sun_azimuth_deg: sun direction, degrees CCW from east.
        sun_elevation_deg: sun elevation, degrees (noon: high).
        ambient: light on faces turned away from the sun (0..1).
        under_ceiling: brightness factor of ground under a ceiling (0..1).
        variation: per-building brightness variation (fraction).
        texture: ground texture amplitude by ground class (fraction of the colour, 0..1): a value
            noise over cells of ``texture_scale`` that brightens and darkens the class's colour;
            classes not listed are flat (the town styles are flat: no texture).
        texture_scale: texture cell size, m.
    """

    name: str
    ground: tuple[tuple[str, RGB], ...]
    structures: tuple[tuple[str, RGB], ...]
    building_colors: tuple[RGB, ...]
    window_color: RGB = (70, 90, 110)
    floor_height: float = 3.2
    window_spacing: float = 2.8
    sky_zenith: RGB = (70, 130, 215)
    sky_horizon: RGB = (185, 210, 235)
    haze_color: RGB = (190, 205, 220)
    ceiling_color: RGB = (55, 55, 58)
    vehicle_colors: tuple[RGB, ...] = (
        (180, 30, 30),
        (30, 60, 160),
        (220, 220, 220),
        (30, 30, 30),
        (200, 160, 40),
    )
    sun_azimuth_deg: float = 135.0
    sun_elevation_deg: float = 65.0
    ambient: float = 0.55
    under_ceiling: float = 0.45
    variation: float = 0.12
    texture: tuple[tuple[str, float], ...] = ()
    texture_scale: float = 0.6

    def palette(self) -> np.ndarray:
        """``(256, 3)`` float32 palette indexed by raster value (shade bit included)."""
        pal = np.zeros((256, 3), dtype=np.float32)
        g = dict(self.ground)
        for name, i in CLASS_INDEX.items():
            pal[i] = g[name]
            pal[i | SHADE_BIT] = np.asarray(g[name], dtype=np.float32) * self.under_ceiling
        return pal

    def texture_amplitudes(self) -> np.ndarray:
        """``(256,)`` float32 texture amplitude indexed by raster value (shade bit included)."""
        amp = np.zeros(256, dtype=np.float32)
        for name, a in self.texture:
            amp[CLASS_INDEX[name]] = amp[CLASS_INDEX[name] | SHADE_BIT] = a
        return amp

    def structure_color(self, kind: str, index: int) -> np.ndarray:
        """Facade colour of structure number ``index`` of a kind (deterministic variation), float32 RGB."""
        h = (index * 2654435761) & 0xFFFFFFFF
        if kind == "building":
            base = np.asarray(self.building_colors[h % len(self.building_colors)], dtype=np.float32)
        else:
            s = dict(self.structures)
            base = np.asarray(s.get(kind, s["other_structure"]), dtype=np.float32)
        jitter = 1.0 + self.variation * (((h >> 8) % 1000) / 500.0 - 1.0) if kind == "building" else 1.0
        return np.clip(base * jitter, 0, 255).astype(np.float32)

    def sun(self) -> np.ndarray:
        """Unit vector towards the sun (world frame)."""
        az, el = math.radians(self.sun_azimuth_deg), math.radians(self.sun_elevation_deg)
        return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])

    def top_light(self) -> float:
        """Brightness of a horizontal top face."""
        return min(1.0, self.ambient + (1.0 - self.ambient) * float(self.sun()[2]) + 0.1)


def _ground(**over: RGB) -> tuple[tuple[str, RGB], ...]:
    base: dict[str, RGB] = {
        "offroad": (112, 118, 86),
        "road": (72, 72, 76),
        "sidewalk": (160, 156, 150),
        "curb": (196, 192, 184),
        "grass": (84, 126, 60),
        "plaza": (176, 166, 150),
        "median": (120, 132, 90),
        "shoulder": (92, 92, 94),
        "parking": (86, 86, 90),
        "water": (60, 96, 130),
        "bridge": (120, 118, 116),
        "other_surface": (128, 124, 118),
        "broken_white": (235, 235, 230),
        "solid_white": (235, 235, 230),
        "double_yellow": (230, 190, 40),
        "solid_yellow": (230, 190, 40),
        "broken_yellow": (230, 190, 40),
        "stop_line": (240, 240, 235),
        "crosswalk": (235, 235, 230),
        "building": (150, 140, 130),
        "barrier": (190, 190, 185),
        "tunnel_wall": (140, 138, 130),
        "pole": (90, 90, 95),
        "pillar": (170, 168, 160),
        "wall": (165, 150, 130),
        "other_structure": (140, 140, 140),
    }
    base.update(over)
    missing = set(GROUND_CLASSES) - set(base)
    if missing:
        raise ValueError(f"style lacks colours for {sorted(missing)}")
    return tuple((k, base[k]) for k in GROUND_CLASSES)


def _structures(**over: RGB) -> tuple[tuple[str, RGB], ...]:
    base: dict[str, RGB] = {
        "building": (170, 150, 130),
        "deck": (150, 148, 142),
        "barrier": (200, 198, 190),
        "tunnel_wall": (150, 146, 136),
        "pole": (95, 95, 100),
        "pillar": (180, 176, 168),
        "wall": (175, 160, 140),
        "other_structure": (150, 150, 150),
    }
    base.update(over)
    return tuple(base.items())


STYLES: dict[str, Style] = {
    # Town03: dense downtown, warm stone and terracotta facades, grey-blue asphalt, packed earth.
    "Town03": Style(
        name="Town03",
        ground=_ground(
            road=(70, 72, 78), sidewalk=(168, 158, 146), offroad=(126, 112, 90), grass=(92, 124, 58)
        ),
        structures=_structures(wall=(180, 150, 120)),
        building_colors=((196, 160, 124), (176, 112, 86), (210, 196, 170), (150, 136, 120)),
        window_color=(64, 84, 104),
        sky_zenith=(66, 124, 210),
        sky_horizon=(186, 208, 232),
    ),
    # Town04: mountain highway, light concrete barriers, lush green verges, pale houses.
    "Town04": Style(
        name="Town04",
        ground=_ground(
            road=(96, 96, 100),
            offroad=(78, 118, 62),
            grass=(70, 136, 58),
            shoulder=(110, 110, 112),
            median=(96, 140, 70),
            sidewalk=(180, 178, 170),
        ),
        structures=_structures(barrier=(214, 212, 204), pillar=(196, 194, 188), tunnel_wall=(170, 164, 150)),
        building_colors=((226, 224, 214), (206, 196, 176), (188, 190, 196)),
        window_color=(80, 96, 120),
        sky_zenith=(56, 120, 220),
        sky_horizon=(176, 206, 240),
    ),
    # Town05: grid city, dark asphalt, glass and steel blue-grey towers, grey pavements.
    "Town05": Style(
        name="Town05",
        ground=_ground(
            road=(58, 60, 64),
            sidewalk=(146, 148, 152),
            curb=(184, 186, 188),
            offroad=(98, 110, 84),
            grass=(76, 114, 62),
            plaza=(150, 150, 154),
        ),
        structures=_structures(barrier=(176, 178, 180), pillar=(160, 162, 166), wall=(140, 144, 150)),
        building_colors=((112, 130, 150), (150, 158, 168), (96, 104, 116), (178, 180, 184)),
        window_color=(40, 64, 96),
        sky_zenith=(74, 134, 216),
        sky_horizon=(192, 214, 236),
    ),
    # Town06: flat highway land, warm light asphalt, dry sandy terrain, red-brick low buildings.
    "Town06": Style(
        name="Town06",
        ground=_ground(
            road=(104, 100, 96),
            offroad=(172, 156, 114),
            grass=(132, 142, 82),
            shoulder=(120, 116, 110),
            median=(150, 146, 96),
            sidewalk=(188, 180, 164),
        ),
        structures=_structures(barrier=(206, 200, 188), wall=(170, 120, 96)),
        building_colors=((160, 88, 70), (186, 120, 90), (140, 100, 86)),
        window_color=(72, 80, 90),
        sky_zenith=(84, 144, 222),
        sky_horizon=(200, 218, 236),
    ),
}


def town_style(town_name: str) -> Style:
    """The style of a town; a real town (``CarlaTown03``) its namesake's; an unknown one a neutral style."""
    if town_name.removeprefix("Carla") in STYLES:
        return STYLES[town_name.removeprefix("Carla")]
    return Style(
        name=town_name,
        ground=_ground(),
        structures=_structures(),
        building_colors=((170, 150, 130), (150, 150, 156), (190, 180, 160)),
    )


def _jit(c: RGB, rng: np.random.Generator, amount: float) -> RGB:
    shift = rng.normal(0.0, amount * 255.0 / 2.0, size=3) + rng.normal(0.0, amount * 255.0 / 2.0)
    return tuple(int(v) for v in np.clip(np.asarray(c, dtype=np.float64) + shift, 0, 255))  # type: ignore[return-value]


TEXTURED_CLASSES = ("offroad", "road", "sidewalk", "grass", "plaza", "median", "shoulder", "parking")
"""Ground classes that the randomisation may give a texture."""


def randomize_style(style: Style, rng: np.random.Generator, amount: float = 0.15) -> Style:
    """A randomised variant of a style: colours, textures, sky and sun.

    Every colour is shifted (one shift shared by the channels plus one per channel); each
    ``TEXTURED_CLASSES`` ground class gets a texture of amplitude up to ``amount`` over cells
    of 0.25-1.2 m; the sky's zenith and horizon colours are shifted by half as much and blended
    towards a random sky tint, and the sun's azimuth moves by up to ``180 * amount`` degrees.

    Args:
        style: the base style.
        rng: random generator (the camera observations pass a child of the environment's seeded
            ``np_random``, so one reset seed gives one style).
        amount: randomisation strength as a fraction of the colour range (0..1).
    """
    tint = rng.uniform(0.0, 255.0, size=3)
    mix = rng.uniform(0.0, amount)

    def sky(c: RGB) -> RGB:
        c2 = np.asarray(_jit(c, rng, amount / 2), dtype=np.float64)
        return tuple(int(v) for v in np.round(c2 + (tint - c2) * mix))  # type: ignore[return-value]

    return replace(
        style,
        ground=tuple((k, _jit(c, rng, amount)) for k, c in style.ground),
        structures=tuple((k, _jit(c, rng, amount)) for k, c in style.structures),
        building_colors=tuple(_jit(c, rng, amount) for c in style.building_colors),
        window_color=_jit(style.window_color, rng, amount),
        sky_zenith=sky(style.sky_zenith),
        sky_horizon=sky(style.sky_horizon),
        sun_azimuth_deg=float(style.sun_azimuth_deg + rng.uniform(-180.0, 180.0) * amount),
        texture=tuple((k, float(rng.uniform(0.0, amount))) for k in TEXTURED_CLASSES),
        texture_scale=float(rng.uniform(0.25, 1.2)),
    )
