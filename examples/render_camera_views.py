"""Write the front-camera view at the start, a junction and a curve of one route per town.

    .venv/bin/python examples/render_camera_views.py               # the real towns (the default map)
    .venv/bin/python examples/render_camera_views.py --map builtin # the hand-built towns
    .venv/bin/python examples/render_camera_views.py --out /tmp/views --scale 2

Each PNG is exactly the 128 x 128 ``camera`` observation (``--scale`` enlarges it with nearest
neighbour for viewing), named by the town drawn. ``camera_views.png`` (``--map builtin``:
``camera_views_builtin.png``) puts them all on one sheet, a row per town, and ``render_Town03.png``
(``render_builtin_Town03.png``) is one ``render_mode="rgb_array"`` frame (chase view, camera,
top-down view, metrics line).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from town_gym.config import MAPS, make_config, map_town
from town_gym.towns import TOWN_NAMES, get_town
from town_gym.views.camera.observation import CameraObservation
from town_gym.views.step_view import view_at_rest

JUNCTION_TAGS = ("junction", "roundabout", "michigan", "ramp", "turn", "five_leg", "t_junction")


def pick_route(town):
    """The route with a junction and the sharpest curve (ties: the lower name)."""

    def score(route):
        dh = np.abs(np.diff(np.unwrap(route.heading)))
        has_junction = any(lane in town.junction_lanes for lane in route.lanes)
        return (has_junction, float(dh.max() / 0.5 if len(dh) else 0.0) > 0.02, -int(route.name[1:]))

    return max(town.routes.values(), key=score)


def view_indices(town, route, lead: float = 12.0) -> dict[str, int]:
    """Path indices of the views: start, ``lead`` m before the first junction, the sharpest curve."""
    s = np.asarray(route.s)
    lop = np.asarray(route.lane_of_point)
    junction = None
    if len(lop) == len(s):
        inside = [i for i in range(len(s)) if route.lanes[lop[i]] in town.junction_lanes]
        if inside:
            junction = int(np.searchsorted(s, max(s[inside[0]] - lead, 0.0)))
    heading = np.unwrap(np.asarray(route.heading))
    window = 10.0
    ahead = np.searchsorted(s, np.minimum(s + window, s[-1]))
    turn = np.abs(heading[ahead] - heading)
    curve = int(np.argmax(turn))
    if junction is None:
        junction = int(len(s) // 2)
    return {"start": 0, "junction": junction, "curve": max(curve - 1, 0)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="docs/images", help="output folder")
    ap.add_argument("--scale", type=int, default=1, help="nearest-neighbour enlargement of each PNG")
    ap.add_argument("--map", default="carla", choices=MAPS, help="which towns Town03-06 are (env.map)")
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    suffix = "" if a.map == "carla" else "_builtin"
    for name in TOWN_NAMES:
        town = get_town(map_town(name, a.map))
        route = pick_route(town)
        cam = CameraObservation(make_config(towns=name, observation="camera", map=a.map))
        cam.reset(view_at_rest(town, route, *route.start), np.random.default_rng(0))
        row = []
        for where, i in view_indices(town, route).items():
            x, y = route.path[i]
            img = cam.observe(view_at_rest(town, route, float(x), float(y), float(route.heading[i])))
            row.append(img)
            path = out / f"camera_{town.name}_{where}.png"
            Image.fromarray(img).resize((128 * a.scale, 128 * a.scale), Image.NEAREST).save(path)
            print(f"{path}  ({route.name} {'/'.join(route.tags)}, s = {route.s[i]:.0f} m)")
        rows.append((f"{name} {route.name}", row))
    if rows:
        s = 2
        sheet = Image.new("RGB", (3 * 128 * s + 4 * 4, len(rows) * (128 * s + 18) + 4), (255, 255, 255))
        draw = ImageDraw.Draw(sheet)
        for r, (label, imgs) in enumerate(rows):
            y = 4 + r * (128 * s + 18)
            draw.text((4, y), f"{label}: start, junction, curve", fill=(0, 0, 0))
            for c, img in enumerate(imgs):
                sheet.paste(
                    Image.fromarray(img).resize((128 * s, 128 * s), Image.NEAREST),
                    (4 + c * (128 * s + 4), y + 14),
                )
        sheet.save(out / f"camera_views{suffix}.png")
        print(out / f"camera_views{suffix}.png")
    print(write_render_frame(out, map_name=a.map))


def write_render_frame(
    out: Path, town: str = "Town03", route: str = "R0", steps: int = 400, map_name: str = "carla"
) -> Path:
    """Drive the route follower and save one ``render_mode="rgb_array"`` frame."""
    from town_gym.env import TownDrivingEnv
    from town_gym.vehicle.follower import RouteFollower

    env = TownDrivingEnv(towns=town, render_mode="rgb_array", map=map_name)
    env.reset(seed=0, options={"route": route})
    follower = RouteFollower()
    for _ in range(steps):
        *_, terminated, truncated, _ = env.step(follower.act(env))
        if terminated or truncated:
            break
    path = out / ("render_" + ("" if map_name == "carla" else "builtin_") + f"{town}.png")
    Image.fromarray(env.render()).save(path)
    env.close()
    return path


if __name__ == "__main__":
    main()
