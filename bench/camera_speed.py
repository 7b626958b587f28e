"""Camera speed: env steps/s with the 128 x 128 camera per town, beside highway-env's image env.

    .venv/bin/python bench/camera_speed.py                       # Town03-06 of both maps, 3000 steps each
    .venv/bin/python bench/camera_speed.py --towns Town05 --steps 1000
    .venv/bin/python bench/camera_speed.py --supersample 2       # the smoother, slower camera
    .venv/bin/python bench/camera_speed.py --compare HEAD~1      # this kernel against a git revision's
    .venv/bin/python bench/camera_speed.py --weather             # cost per frame of each weather preset

Every measurement runs in a fresh subprocess (one env per process), so each memory figure
belongs to that env alone: RSS (resident pages, raster pages included) and PSS (shared pages
divided among the processes mapping them; the raster memory map is shared between processes).

- town-gym: ``TownDrivingEnv(observation="camera")``, seeded random actions from the 147-action
  table, resetting on episode end; reset time is included. A ``state``-observation run gives the
  cost of the env core alone.
- highway-env: ``highway-v0`` with no other vehicles (ego only), its image observation
  ``GrayscaleObservation`` at 128 x 128 (highway-env renders RGB with pygame and converts), and
  ``policy_frequency = simulation_frequency = 20`` so that one step is one 0.05 s simulation
  step like ours. highway-env draws nothing when ``SDL_VIDEODRIVER=dummy`` (its viewer disables
  itself and the observation is all zeros), so this run uses SDL's ``offscreen`` driver with
  ``offscreen_rendering=True``; the script checks that the frames are not blank.
- highway-env on our towns: the same image observation with highway-env's own road drawing and
  lane bookkeeping on a town's ``RoadNetwork`` (what using highway-env for these maps would cost).
- Raster: time to build a town's raster (paint + mip pyramid + write) in an empty cache folder,
  and to load it again (memory map).

- Side by side (``--compare REV``): the camera renderer of git revision ``REV`` (its
  ``town_gym/views/camera/renderer.py``, loaded from ``git show``) and this checkout's, on the same town
  raster and poses (six routes, a box ahead in every other frame), in blocks that alternate
  old/new and new/old, so a change of machine load hits both; prints ms per frame, the new/old
  ratio per round, whether the frames are bit-identical (also under every weather preset, on
  the same poses), and ``uptime`` before and after.
- Weather (``--weather``): the camera renderer under every preset of
  ``town_gym.views.camera.weather.WEATHERS`` (and ``clear_noon`` with the randomised style) on the same
  poses, alternating as above; prints CPU ms per frame and the ratio to ``clear_noon`` per round.

Figures are printed, never asserted. Timings on a shared machine are noisy.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

# highway-env's ego-only 128 x 128 image observation, the same in every highway-env measurement.
HIGHWAY_IMAGE_CONFIG = {
    "observation": {
        "type": "GrayscaleObservation",
        "observation_shape": (128, 128),
        "stack_size": 1,
        "weights": [0.2989, 0.5870, 0.1140],
        "scaling": 1.75,
    },
    "vehicles_count": 0,
    "offscreen_rendering": True,
    "duration": 10_000,
}


def _memory() -> dict:
    out = {}
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                out["rss_mb"] = int(line.split()[1]) / 1024
    try:
        with open("/proc/self/smaps_rollup") as f:
            for line in f:
                if line.startswith("Pss:"):
                    out["pss_mb"] = int(line.split()[1]) / 1024
    except OSError:
        pass
    return out


def job_town(town: str, steps: int, observation: str, supersample: int) -> dict:
    import gymnasium as gym  # noqa: F401

    from town_gym.env import TownDrivingEnv

    kw = {"camera": {"supersample": supersample}} if observation != "state" else {}
    env = TownDrivingEnv(towns=town, observation=observation, map="builtin", **kw)  # CarlaTownNN: real
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    for _ in range(50):  # warm-up (compiles / loads the kernels' caches)
        obs, r, te, tr, _ = env.step(int(rng.integers(147)))
        if te or tr:
            env.reset()
    actions = rng.integers(147, size=steps)
    episodes = 0
    t0, c0 = time.perf_counter(), time.process_time()
    for a in actions:
        obs, r, te, tr, _ = env.step(int(a))
        if te or tr:
            env.reset()
            episodes += 1
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    out = {
        "town": town,
        "observation": observation,
        "steps": steps,
        "episodes": episodes,
        "steps_per_s": steps / wall,
        "steps_per_cpu_s": steps / cpu,
    }
    if observation == "camera":
        out["obs_std"] = float(np.asarray(obs).std())
    out.update(_memory())
    return out


def job_highway(steps: int, native: bool = False) -> dict:
    os.environ["SDL_VIDEODRIVER"] = "offscreen"
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    import gymnasium as gym
    import highway_env  # noqa: F401

    config = dict(HIGHWAY_IMAGE_CONFIG)
    if not native:  # one step = one 0.05 s simulation step, as ours
        config.update({"policy_frequency": 20, "simulation_frequency": 20})
    env = gym.make("highway-v0", config=config)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    stds = []
    for _ in range(20):
        obs, r, te, tr, _ = env.step(int(rng.integers(env.action_space.n)))
        stds.append(float(np.asarray(obs).std()))
        if te or tr:
            env.reset()
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        obs, r, te, tr, _ = env.step(int(rng.integers(env.action_space.n)))
        if te or tr:
            env.reset()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    freq = "its defaults: policy 1 Hz, simulation 15 Hz" if native else "policy = simulation = 20 Hz"
    out = {
        "env": f"highway-v0 GrayscaleObservation 128x128, ego only, {freq}",
        "steps": steps,
        "steps_per_s": steps / wall,
        "steps_per_cpu_s": steps / cpu,
        "obs_shape": list(np.asarray(obs).shape),
        "obs_std": float(np.asarray(obs).std()),
        "blank": bool(max(stds) == 0.0),
        "sdl_videodriver": os.environ["SDL_VIDEODRIVER"],
    }
    out.update(_memory())
    return out


def job_highway_town(town_name: str, steps: int) -> dict:
    """highway-env's own GrayscaleObservation and lane bookkeeping on one of our towns' road networks."""
    os.environ["SDL_VIDEODRIVER"] = "offscreen"
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    from highway_env.envs.highway_env import HighwayEnv
    from highway_env.road.road import Road

    from town_gym.towns import get_town

    town = get_town(town_name)
    start = town.routes["R0"].start

    class TownHighwayEnv(HighwayEnv):
        def _create_road(self) -> None:
            self.road = Road(network=town.network, np_random=self.np_random, record_history=False)

        def _create_vehicles(self) -> None:
            ego = self.action_type.vehicle_class(self.road, np.array(start[:2]), start[2], 5.0)
            self.controlled_vehicles = [ego]
            self.road.vehicles.append(ego)

    config = HighwayEnv.default_config()
    config.update(HIGHWAY_IMAGE_CONFIG)
    config.update(
        {
            "policy_frequency": 20,
            "simulation_frequency": 20,
            "offroad_terminal": False,
        }
    )
    env = TownHighwayEnv(config=config)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    obs, *_ = env.step(1)
    n_lanes = sum(len(v) for to in town.network.graph.values() for v in to.values())
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        obs, r, te, tr, _ = env.step(int(rng.integers(env.action_space.n)))
        if te or tr:
            env.reset()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {
        "env": f"highway-env GrayscaleObservation 128x128 on {town_name}'s network ({n_lanes} lanes)",
        "steps": steps,
        "steps_per_s": steps / wall,
        "steps_per_cpu_s": steps / cpu,
        "obs_std": float(np.asarray(obs).std()),
        "blank": bool(np.asarray(obs).max() == 0),
        "sdl_videodriver": "offscreen",
        **_memory(),
    }


def job_highway_dummy() -> dict:
    os.environ["SDL_VIDEODRIVER"] = "dummy"
    import gymnasium as gym
    import highway_env  # noqa: F401

    config = {
        "observation": {
            "type": "GrayscaleObservation",
            "observation_shape": (128, 128),
            "stack_size": 1,
            "weights": [0.2989, 0.5870, 0.1140],
        },
        "vehicles_count": 0,
        "offscreen_rendering": True,
    }
    env = gym.make("highway-v0", config=config)
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(1)
    return {
        "sdl_videodriver": "dummy",
        "obs_std": float(np.asarray(obs).std()),
        "blank": bool(np.asarray(obs).max() == 0),
    }


def job_raster(town: str) -> dict:
    from town_gym.towns import get_town
    from town_gym.views.camera.raster import RasterParams, load_or_build_raster

    t = get_town(town)
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        r = load_or_build_raster(t, RasterParams(), directory=d)
        build = time.perf_counter() - t0
        t0 = time.perf_counter()
        r2 = load_or_build_raster(t, RasterParams(), directory=d)
        load = time.perf_counter() - t0
        size = os.path.getsize(r2.path) / 2**20
    return {
        "town": town,
        "build_s": build,
        "load_s": load,
        "raster_mb": size,
        "level0": [int(r.widths[0]), int(r.heights[0])],
        "levels": int(r.levels),
    }


def _uptime() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True, check=False).stdout.strip()


def bench_poses(town, n: int) -> list[tuple[float, float, float, np.ndarray | None]]:
    """``n`` camera poses spread over a town's routes; every other one has a car 12 m ahead."""
    poses = []
    routes = list(town.routes.values())
    per = max(n // len(routes), 1)
    for route in routes:
        for k, i in enumerate(np.linspace(0, len(route.path) - 1, per).astype(int)):
            x, y, yaw = float(route.path[i, 0]), float(route.path[i, 1]), float(route.heading[i])
            car = np.array([[x + 12 * np.cos(yaw), y + 12 * np.sin(yaw), yaw + 0.2, 4.5, 1.9]])
            poses.append((x, y, yaw, car if k % 2 else None))
    return poses


def alternate(render_fns: dict, poses: list, rounds: int) -> dict[str, list[float]]:
    """CPU ms per frame of each renderer per round, the order of the renderers turning each round."""
    names = list(render_fns)
    for fn in render_fns.values():  # warm-up: compile, touch the raster pages
        for x, y, yaw, veh in poses[:5]:
            fn(x, y, yaw, veh)
    ms: dict[str, list[float]] = {k: [] for k in names}
    for r in range(rounds):
        for name in names if r % 2 == 0 else names[::-1]:
            fn = render_fns[name]
            c0 = time.process_time()
            for x, y, yaw, veh in poses:
                fn(x, y, yaw, veh)
            ms[name].append((time.process_time() - c0) * 1000.0 / len(poses))
    return ms


# a revision from before the folders (docs/architecture.md, "Where things moved") kept the renderer
# at its old path, importing the camera and the town model from their old modules
_OLD_RENDERER = "town_gym/camera/renderer.py"
_OLD_IMPORTS = (("town_gym.camera.", "town_gym.views.camera."), ("town_gym.town ", "town_gym.road.town "))


def _load_renderer_at(rev: str):
    """The camera renderer module of git revision ``rev``, imported under another name."""
    import importlib.util

    show = subprocess.run(
        ["git", "show", f"{rev}:town_gym/views/camera/renderer.py"], capture_output=True, text=True
    )
    if show.returncode == 0:
        src = show.stdout
    else:
        src = subprocess.run(
            ["git", "show", f"{rev}:{_OLD_RENDERER}"], capture_output=True, text=True, check=True
        ).stdout
        for old, new in _OLD_IMPORTS:
            src = src.replace(f"from {old}", f"from {new}")
    d = tempfile.mkdtemp(prefix="camera_speed_")
    path = os.path.join(d, "renderer_rev.py")
    with open(path, "w") as f:
        f.write(src)
    spec = importlib.util.spec_from_file_location("renderer_rev", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def job_compare(rev: str, town_name: str, frames: int, rounds: int, supersample: int) -> dict:
    from town_gym.towns import get_town
    from town_gym.views.camera import renderer as new
    from town_gym.views.camera.config import CameraConfig
    from town_gym.views.camera.observation import TownAssets, episode_style
    from town_gym.views.camera.style import town_style
    from town_gym.views.camera.weather import WEATHERS

    old = _load_renderer_at(rev)
    town = get_town(town_name)
    cfg = CameraConfig(supersample=supersample)
    raster, scene = TownAssets(cfg).get(town)
    style = town_style(town_name)
    cams = {
        "old": old.CameraRenderer(town, raster, cfg, style, old.SceneGeometry(town)),
        "new": new.CameraRenderer(town, raster, cfg, style, scene),
    }
    poses = bench_poses(town, frames)
    same = all(
        np.array_equal(cams["old"].render(x, y, yaw, veh), cams["new"].render(x, y, yaw, veh))
        for x, y, yaw, veh in poses
    )
    # the weather presets' effects are branches of the same kernel: their frames are compared too
    # (None: REV is from before the presets)
    weathers_differ: list[str] | None = []
    for name, w in WEATHERS.items():
        st = episode_style(cfg, town_name, None, w)
        try:
            o = old.CameraRenderer(town, raster, cfg, st, cams["old"].scene, w)
        except TypeError:
            weathers_differ = None
            break
        n = new.CameraRenderer(town, raster, cfg, st, scene, w)
        if not all(np.array_equal(o.render(*p), n.render(*p)) for p in poses):
            weathers_differ.append(name)
    fns = {k: (lambda x, y, yaw, veh, c=c: c.render(x, y, yaw, veh)) for k, c in cams.items()}
    ms = alternate(fns, poses, rounds)
    out = {"town": town_name, "frames": len(poses), "identical": same, "weathers_differ": weathers_differ}
    return {**out, "ms": ms}


def job_weather(town_name: str, frames: int, rounds: int, supersample: int) -> dict:
    from town_gym.towns import get_town
    from town_gym.views.camera.config import CameraConfig
    from town_gym.views.camera.observation import TownAssets, episode_style
    from town_gym.views.camera.renderer import CameraRenderer
    from town_gym.views.camera.weather import WEATHERS

    town = get_town(town_name)
    cfg = CameraConfig(supersample=supersample)
    raster, scene = TownAssets(cfg).get(town)
    cams = {
        name: CameraRenderer(town, raster, cfg, episode_style(cfg, town_name, None, w), scene, w)
        for name, w in WEATHERS.items()
    }
    rand_cfg = CameraConfig(supersample=supersample, randomize_style=True)
    style = episode_style(rand_cfg, town_name, np.random.default_rng(0))
    cams["clear_noon, randomised style"] = CameraRenderer(town, raster, cfg, style, scene)
    fns = {k: (lambda x, y, yaw, veh, c=c: c.render(x, y, yaw, veh)) for k, c in cams.items()}
    return {"town": town_name, "ms": alternate(fns, bench_poses(town, frames), rounds)}


def run_weather(towns: list[str], frames: int, rounds: int, supersample: int) -> None:
    print(f"camera cost per frame by weather, supersample {supersample}; uptime before: {_uptime()}")
    for t in towns:
        r = _run(["weather", t, str(frames), str(rounds), str(supersample)])
        if "error" in r:
            print(f"  {t}: {r['error']}")
            continue
        base = r["ms"]["clear_noon"]
        for name, ms in r["ms"].items():
            ratios = [v / b for v, b in zip(ms, base, strict=True)]
            print(
                f"  {t} {name:28s} CPU ms/frame median {np.median(ms):.3f} (rounds "
                f"{' '.join(f'{v:.3f}' for v in ms)}); / clear_noon median {np.median(ratios):.2f}"
            )
    print(f"uptime after: {_uptime()}")


def _weathers_line(differ: list[str] | None) -> str:
    if differ is None:
        return "no weather presets at REV"
    return f"under every weather preset: {'yes' if not differ else 'no, not under ' + ', '.join(differ)}"


def run_compare(rev: str, towns: list[str], frames: int, rounds: int, supersample: int) -> None:
    print(f"camera kernel at {rev} (old) against this checkout (new), supersample {supersample}")
    print(f"uptime before: {_uptime()}")
    for t in towns:
        r = _run(["compare", rev, t, str(frames), str(rounds), str(supersample)])
        if "error" in r:
            print(f"  {t}: {r['error']}")
            continue
        old, new = r["ms"]["old"], r["ms"]["new"]
        ratios = [n / o for n, o in zip(new, old, strict=True)]
        print(
            f"  {t}: {r['frames']} frames x {rounds} rounds, CPU ms/frame old "
            f"{' '.join(f'{v:.3f}' for v in old)} | new {' '.join(f'{v:.3f}' for v in new)}; "
            f"new/old per round {' '.join(f'{v:.3f}' for v in ratios)} (median {np.median(ratios):.3f}); "
            f"frames bit-identical: {r['identical']}; {_weathers_line(r['weathers_differ'])}"
        )
    print(f"uptime after: {_uptime()}")


def _run(args: list[str]) -> dict:
    res = subprocess.run(
        [sys.executable, __file__, "--job", *args], capture_output=True, text=True, check=False
    )
    if res.returncode != 0:
        return {
            "error": res.stderr.strip().splitlines()[-1] if res.stderr.strip() else f"exit {res.returncode}"
        }
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--towns", nargs="*", default=None,
                    help="towns: Town03-06 built-in, CarlaTown01-07 real (default: the four of both)")
    ap.add_argument("--steps", type=int, default=3000, help="timed env steps per town")
    ap.add_argument("--highway-steps", type=int, default=300, help="timed highway-env steps")
    ap.add_argument("--supersample", type=int, default=1, help="camera rays per pixel along each axis")
    ap.add_argument("--compare", metavar="REV", help="time this camera kernel against git revision REV's")
    ap.add_argument("--weather", action="store_true", help="time every weather preset against clear_noon")
    ap.add_argument("--frames", type=int, default=120, help="--compare, --weather: poses per town")
    ap.add_argument("--rounds", type=int, default=6, help="--compare, --weather: alternating timing rounds")
    ap.add_argument("--job", nargs="+", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.job:
        kind, *rest = a.job
        if kind == "town":
            out = job_town(rest[0], int(rest[1]), rest[2], int(rest[3]))
        elif kind == "highway":
            out = job_highway(int(rest[0]), rest[1] == "native")
        elif kind == "highway_town":
            out = job_highway_town(rest[0], int(rest[1]))
        elif kind == "highway_dummy":
            out = job_highway_dummy()
        elif kind == "weather":
            out = job_weather(rest[0], int(rest[1]), int(rest[2]), int(rest[3]))
        elif kind == "compare":
            out = job_compare(rest[0], rest[1], int(rest[2]), int(rest[3]), int(rest[4]))
        else:
            out = job_raster(rest[0])
        print(json.dumps(out))
        return
    from town_gym.towns import TOWN_NAMES

    towns = a.towns or [t for b in TOWN_NAMES for t in (b, f"Carla{b}")]  # TownNN: built-in
    if a.compare:
        run_compare(a.compare, towns, a.frames, a.rounds, a.supersample)
        return
    if a.weather:
        run_weather(towns, a.frames, a.rounds, a.supersample)
        return
    print(
        f"camera 128x128, supersample {a.supersample}; {a.steps} steps per town; load average "
        f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs (timings noisy when other jobs run)"
    )
    print("\nraster (0.1 m/texel, mip levels to 12.8 m):")
    for t in towns:
        r = _run(["raster", t])
        if "error" in r:
            print(f"  {t}: {r['error']}")
            continue
        print(
            f"  {t}: level 0 {r['level0'][0]}x{r['level0'][1]}, {r['levels']} levels, "
            f"{r['raster_mb']:.0f} MB; "
            f"build {r['build_s']:.2f} s, load {r['load_s'] * 1000:.1f} ms"
        )
    print("\nenv steps/s, one process (wall clock; per CPU second in brackets):")
    cam_by_town: dict[str, float] = {}
    cam_cpu: dict[str, float] = {}
    for t in towns:
        for obs in ("state", "camera"):
            r = _run(["town", t, str(a.steps), obs, str(a.supersample)])
            if "error" in r:
                print(f"  {t} {obs}: {r['error']}")
                continue
            if obs == "camera":
                cam_by_town[t] = r["steps_per_s"]
                cam_cpu[t] = r["steps_per_cpu_s"]
            extra = f", frame std {r['obs_std']:.1f}" if "obs_std" in r else ""
            print(
                f"  {t:7s} {obs:7s} {r['steps_per_s']:7.0f} ({r['steps_per_cpu_s']:7.0f})  "
                f"RSS {r.get('rss_mb', 0):.0f} MB, PSS {r.get('pss_mb', 0):.0f} MB{extra}"
            )
    d = _run(["highway_dummy"])
    print(
        f"\nhighway-env under SDL_VIDEODRIVER=dummy: frame std {d.get('obs_std', float('nan')):.1f}, "
        f"blank={d.get('blank')}"
    )
    for mode in ("matched", "native"):
        h = _run(["highway", str(a.highway_steps), mode])
        if "error" in h:
            print(f"highway-env: {h['error']}")
            continue
        print(
            f"{h['env']} (SDL_VIDEODRIVER={h['sdl_videodriver']}): {h['steps_per_s']:.0f} steps/s "
            f"({h['steps_per_cpu_s']:.0f}), frame std {h['obs_std']:.1f}, blank={h['blank']}, "
            f"RSS {h.get('rss_mb', 0):.0f} MB"
        )
        if cam_by_town:
            print(
                f"  camera env / this: {min(cam_by_town.values()) / h['steps_per_s']:.1f}x to "
                f"{max(cam_by_town.values()) / h['steps_per_s']:.1f}x wall clock, "
                f"{min(cam_cpu.values()) / h['steps_per_cpu_s']:.1f}x to "
                f"{max(cam_cpu.values()) / h['steps_per_cpu_s']:.1f}x per CPU second (slowest to fastest)"
            )
    for t, rate in cam_by_town.items():
        h = _run(["highway_town", t, str(max(a.highway_steps // 10, 20))])
        if "error" in h:
            print(f"highway-env on {t}: {h['error']}")
            continue
        print(
            f"{h['env']}: {h['steps_per_s']:.1f} steps/s ({h['steps_per_cpu_s']:.1f}), frame std "
            f"{h['obs_std']:.1f}, blank={h['blank']}, RSS {h.get('rss_mb', 0):.0f} MB; "
            f"camera env / this: {rate / h['steps_per_s']:.0f}x "
            f"({cam_cpu[t] / h['steps_per_cpu_s']:.0f}x per CPU s)"
        )


if __name__ == "__main__":
    main()
