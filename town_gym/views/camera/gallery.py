"""A picture grid of the camera in every weather preset (the images in ``docs/weather.md``).

    python -m town_gym.views.camera.gallery docs/images/weather_presets.png
    python -m town_gym.views.camera.gallery docs/images/weather_randomised.png --randomised

Rows are town views (a town, a route and a point along it), columns the presets of
:data:`town_gym.views.camera.weather.WEATHERS` (``--randomised``: six randomised styles of ClearNoon,
seeds 0-5). Each tile is the agent's camera at 256 x 192 with 2 x 2 rays per pixel, a car 14 m
ahead, and the tile's name drawn in its corner.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np
from PIL import Image, ImageDraw

from town_gym.towns import get_town
from town_gym.views.camera.config import CameraConfig
from town_gym.views.camera.observation import TownAssets, episode_style
from town_gym.views.camera.renderer import CameraRenderer
from town_gym.views.camera.weather import WEATHERS

VIEWS = (("Town03", "R0", 0.3), ("Town05", "R2", 0.2), ("Town04", "R1", 0.5), ("Town06", "R3", 0.35))
"""(town, route, fraction of the route's length) of each row."""
TILE = CameraConfig(width=256, height=192, supersample=2)


def tiles(randomised: bool = False) -> list[list[tuple[str, np.ndarray]]]:
    """Rows of (label, image) tiles, one row per view of :data:`VIEWS`."""
    rows = []
    for town_name, route_name, frac in VIEWS:
        town = get_town(town_name)
        raster, scene = TownAssets(TILE).get(town)
        route = town.routes[route_name]
        i = int(frac * (len(route.path) - 1))
        x, y, yaw = float(route.path[i, 0]), float(route.path[i, 1]), float(route.heading[i])
        car = np.array([[x + 14 * np.cos(yaw), y + 14 * np.sin(yaw), yaw, 4.5, 1.9]])
        row = []
        if randomised:
            cfg = replace(TILE, randomize_style=True)
            for seed in range(6):
                style = episode_style(cfg, town_name, np.random.default_rng(seed))
                cam = CameraRenderer(town, raster, TILE, style, scene)
                row.append((f"seed {seed}", cam.render(x, y, yaw, car)))
        else:
            for name, w in WEATHERS.items():
                cam = CameraRenderer(town, raster, TILE, episode_style(TILE, town_name, None, w), scene, w)
                row.append((name, cam.render(x, y, yaw, car)))
        rows.append(row)
    return rows


def grid(rows: list[list[tuple[str, np.ndarray]]]) -> Image.Image:
    """The tiles side by side, labelled."""
    img = Image.fromarray(np.concatenate([np.concatenate([t for _, t in r], axis=1) for r in rows], axis=0))
    draw = ImageDraw.Draw(img)
    for i, row in enumerate(rows):
        for j, (label, _) in enumerate(row):
            x0, y0 = j * TILE.width, i * TILE.height
            draw.rectangle([x0, y0, x0 + 6 * len(label) + 6, y0 + 13], fill=(0, 0, 0))
            draw.text((x0 + 3, y0 + 1), label, fill=(255, 255, 255))
    return img


def main() -> None:
    """Write the grid named on the command line."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("path", help="PNG file to write")
    ap.add_argument("--randomised", action="store_true", help="randomised styles instead of the presets")
    a = ap.parse_args()
    grid(tiles(a.randomised)).save(a.path)
    print(f"wrote {a.path}")


if __name__ == "__main__":
    main()
