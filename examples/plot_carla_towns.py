"""Draw the real CARLA towns (roads, sidewalks, markings) from their OpenDRIVE files.

Writes ``docs/images/carla_map_TownNN.png`` for each town named on the command line (default:
all seven), with its routes R0-R5 and generated buildings, and, with ``--camera``, front-camera
frames of each: ``docs/images/carla_camera_TownNN.png`` (three 256 x 256 frames: 15 m into R0,
the middle of R2 and of R5). Road networks: CARLA Simulator, Computer Vision Center (CVC), UAB.

    python examples/plot_carla_towns.py Town03 Town05 --camera
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from PIL import Image

from town_gym.towns import get_town
from town_gym.towns.opendrive.carla_towns import ATTRIBUTION, CARLA_TOWNS, town_name
from town_gym.views.map_plot import plot_town_map

OUT = Path(__file__).resolve().parents[1] / "docs" / "images"


def draw_map(carla_name: str) -> Path:
    town = get_town(town_name(carla_name))
    fig = plot_town_map(town, routes=True, dpi=150, size_in=12.0)
    fig.axes[0].set_title(
        f"{town.name}: {len(town.lane_ids)} lanes ({len(town.junction_lanes)} in junctions); "
        f"road network: {ATTRIBUTION}",
        fontsize=9,
    )
    path = OUT / f"carla_map_{carla_name}.png"
    fig.savefig(path, dpi=150)
    return path


def draw_camera(carla_name: str) -> Path:
    """Three 256 x 256 front-camera frames side by side: 15 m into R0, the middle of R2 and of R5."""
    from town_gym.views.camera.config import CameraConfig
    from town_gym.views.camera.observation import TownAssets
    from town_gym.views.camera.renderer import CameraRenderer
    from town_gym.views.camera.style import town_style

    town = get_town(town_name(carla_name))
    cfg = CameraConfig(width=256, height=256)
    raster, scene = TownAssets(cfg).get(town)
    renderer = CameraRenderer(town, raster, cfg, town_style(town.name), scene)
    frames = []
    for r, frac in (("R0", None), ("R2", 0.5), ("R5", 0.5)):
        route = town.routes[r]
        s = 15.0 if frac is None else frac * route.length
        k = int(np.searchsorted(route.s, s))
        x, y = route.path[k]
        frames.append(np.asarray(renderer.render(float(x), float(y), float(route.heading[k]))))
    path = OUT / f"carla_camera_{carla_name}.png"
    Image.fromarray(np.concatenate(frames, axis=1)).save(path)
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("towns", nargs="*", default=list(CARLA_TOWNS))
    ap.add_argument("--camera", action="store_true", help="also render camera frames of each town")
    args = ap.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    for name in args.towns:
        print(draw_map(name))
        if args.camera:
            print(draw_camera(name))


if __name__ == "__main__":
    main()
