"""Weather presets and appearance randomisation of the camera (``docs/weather.md``)."""

from pathlib import Path
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

import town_gym  # noqa: F401  (registers the envs)
from town_gym.config import make_config
from town_gym.towns import TOWN_NAMES, get_town
from town_gym.views.camera.config import CameraConfig
from town_gym.views.camera.observation import TownAssets, episode_style
from town_gym.views.camera.renderer import BirdviewRenderer, CameraRenderer
from town_gym.views.camera.shadows import shadow_mask
from town_gym.views.camera.style import town_style
from town_gym.views.camera.weather import WEATHERS

# ClearNoon frames of the code before the weather presets (commit 720c245's renderer, rendered on
# the development machine and checked there against its SHA-256 digests): every built-in town at six
# route poses with a car ahead (camera) and beside (bird's-eye view), and a built-in Town05 episode.
REFERENCE = Path(__file__).parent / "data" / "clear_noon_reference.npz"
# Frames of every preset and of traffic, rendered by the camera kernel before it took packed
# arguments (main 8b7431f, checked bit-identical there against the packed one): see weather_frames.
WEATHER_REFERENCE = Path(__file__).parent / "data" / "weather_reference.npz"


def _poses(town):
    for name in ("R0", "R3"):
        route = town.routes[name]
        for i in np.linspace(0, len(route.path) - 1, 3).astype(int):
            yield float(route.path[i, 0]), float(route.path[i, 1]), float(route.heading[i])


def clear_noon_frames():
    """The frames of ``REFERENCE``, rendered by the code under test."""
    out = {}
    for name in TOWN_NAMES:
        town = get_town(name)
        raster, scene = TownAssets(CameraConfig()).get(town)
        style = town_style(name)
        cam = CameraRenderer(town, raster, CameraConfig(), style, scene)
        bev = BirdviewRenderer(raster, CameraConfig(), style)
        frames, tops = [], []
        for x, y, yaw in _poses(town):
            ahead = np.array([[x + 12 * np.cos(yaw), y + 12 * np.sin(yaw), yaw + 0.3, 4.5, 1.9]])
            frames.append(cam.render(x, y, yaw, ahead))
            tops.append(bev.render(x, y, yaw, 4.6, 2.0, np.array([[x + 8.0, y, 0.0, 4.5, 1.9]])))
        out[f"{name}_camera"], out[f"{name}_birdview"] = np.stack(frames), np.stack(tops)
    env = gym.make("TownGym/Town05-v0", map="builtin")
    obs, _ = env.reset(seed=3)
    frames = [obs] + [env.step(a)[0] for a in (94, 94, 80, 108, 94, 60, 60, 130)]
    env.close()
    out["env"] = np.stack(frames)
    return out


def _start_renderer(town_name="Town05", route="R0", cfg=None, style=None, **kw):
    town = get_town(town_name)
    raster, scene = TownAssets(CameraConfig()).get(town)
    cam = CameraRenderer(town, raster, cfg or CameraConfig(), style or town_style(town_name), scene, **kw)
    return cam, town.routes[route].start


def test_boxes_take_a_height_and_a_colour():
    """Pedestrians and trucks: an (N, 7) box row sets its height and colour; (N, 5) rows are cars."""
    cam, (x, y, yaw) = _start_renderer()
    ahead = (x + 10 * np.cos(yaw), y + 10 * np.sin(yaw))

    def rows_covered(height, color=0xFF00FF):
        img = cam.render(x, y, yaw, np.array([[*ahead, yaw, 0.5, 0.5, height, color]])).astype(int)
        mask = (img[..., 1] < 10) & (img[..., 0] > 100) & (np.abs(img[..., 0] - img[..., 2]) < 3)
        return np.flatnonzero(mask.any(axis=1))

    walker, short = rows_covered(1.8), rows_covered(0.9)
    assert len(walker) > 0 and len(short) > 0
    assert walker.min() < short.min() and walker.max() == short.max()  # same feet, taller head
    car5 = cam.render(x, y, yaw, np.array([[*ahead, yaw, 4.5, 1.9]]))
    car7 = cam.render(x, y, yaw, np.array([[*ahead, yaw, 4.5, 1.9, 1.5, -1]]))
    assert np.array_equal(car5, car7)


def test_clear_noon_frames_are_those_of_before():
    """The default protocol's observations (camera, bird's-eye view, env frames) did not change.

    On the development machine they are bit-identical. The kernels are compiled with fastmath for
    the host CPU and the town geometry may move by an ulp, which can flip a pixel on an edge: so a
    few pixels may differ, but no shading, colour or weather change passes (those move most pixels).
    """
    _assert_frames_match(np.load(REFERENCE), clear_noon_frames())
    assert make_config().weather == "clear_noon"


def _assert_frames_match(ref, now):
    """``now`` has the frames of ``ref``, up to the few edge pixels another CPU's rounding may flip."""
    assert sorted(now) == sorted(ref.files)
    for key in ref.files:
        a, b = ref[key].astype(np.int16), now[key].astype(np.int16)
        assert a.shape == b.shape, key
        diff = np.abs(a - b)
        assert (diff > 0).mean() <= 0.005, f"{key}: {100 * (diff > 0).mean():.2f} % of the values changed"
        assert diff.mean() <= 0.5, f"{key}: mean change {diff.mean():.2f} levels"


def weather_frames():
    """The frames of ``WEATHER_REFERENCE``, rendered by the code under test.

    Every town under every preset and under a randomised style, at two route poses with a walker,
    a truck and a coloured car in view (``(N, 7)`` boxes), and an env episode with traffic and
    pedestrians on the built-in Town03 under random weather (three resets).
    """
    out = {}
    boxes = np.array([[7.0, 2.0, 0.0, 0.5, 0.5, 1.8, 0xFF00FF], [20.0, -3.0, -0.1, 9.0, 2.5, 3.5, -1],
                      [5.0, -3.5, 3.0, 4.4, 1.8, 1.4, 0x3366AA]])  # forward, left (m), heading offset
    cfg = CameraConfig()
    for name in TOWN_NAMES:
        town = get_town(name)
        raster, scene = TownAssets(cfg).get(town)
        styles = {w: (episode_style(cfg, name, None, WEATHERS[w]), WEATHERS[w]) for w in WEATHERS}
        rand_cfg = CameraConfig(randomize_style=True)
        styles["random_style"] = (episode_style(rand_cfg, name, np.random.default_rng(5)), None)
        poses = list(_poses(town))[1::3]
        for key, (style, weather) in styles.items():
            cam = CameraRenderer(town, raster, cfg, style, scene, weather)
            frames = []
            for x, y, yaw in poses:
                c, s = np.cos(yaw), np.sin(yaw)
                b = boxes.copy()
                b[:, 0] = x + c * boxes[:, 0] - s * boxes[:, 1]
                b[:, 1] = y + s * boxes[:, 0] + c * boxes[:, 1]
                b[:, 2] += yaw
                frames.append(cam.render(x, y, yaw, b))
            out[f"{name}_{key}"] = np.stack(frames)
    env = gym.make("TownGym/Town03-v0", map="builtin", weather="random", traffic_density=20, pedestrians=60)
    frames = []
    for seed in (1, 2, 3):
        frames.append(env.reset(seed=seed)[0])
        frames += [env.step(a)[0] for a in (94, 94, 80, 108, 94, 60)]
    env.close()
    out["env_traffic"] = np.stack(frames)
    return out


def test_every_preset_and_traffic_render_the_frames_of_before():
    """Weather effects, box heights and colours and traffic frames did not change (see above)."""
    _assert_frames_match(np.load(WEATHER_REFERENCE), weather_frames())


def _frames(weather_name, town_name="Town05", n=6, cfg=None):
    """Frames and the renderer under a weather at ``n`` poses along R0 and R3."""
    town = get_town(town_name)
    cfg = cfg or CameraConfig()
    raster, scene = TownAssets(cfg).get(town)
    w = WEATHERS[weather_name]
    cam = CameraRenderer(town, raster, cfg, episode_style(cfg, town_name, None, w), scene, w)
    poses = list(_poses(town))[:n]
    return [cam.render(x, y, yaw) for x, y, yaw in poses], cam


def _luma(img):
    return img.astype(np.float64) @ np.array([0.299, 0.587, 0.114])


def test_fog_lowers_the_contrast_of_distant_pixels():
    """Contrast (luminance spread of the ground) by distance band: fog takes far more far away."""
    clear, cam = _frames("clear_noon")
    fog, _ = _frames("fog")
    dist = cam.tg  # ground distance of each pixel's ray, m (inf above the horizon)
    near, far = (dist > 4) & (dist < 12), (dist > 45) & (dist < 200)

    def contrast(frames, band):
        return float(np.mean([_luma(f)[band].std() for f in frames]))

    keep_near = contrast(fog, near) / contrast(clear, near)
    keep_far = contrast(fog, far) / contrast(clear, far)
    # (the far band also holds nearer walls in front of the far ground: it keeps more than the fog
    # law's 20 % at 45 m)
    assert keep_far < 0.5 < 0.8 < keep_near, (keep_near, keep_far)
    fog_col = np.asarray(WEATHERS["fog"].haze_color, dtype=float)
    off = [np.abs(f.astype(float) - fog_col).sum(-1) for f in fog]
    assert np.mean([o[far].mean() for o in off]) < 0.4 * np.mean([o[near].mean() for o in off])


def test_night_is_dark_except_in_the_headlight_cone():
    clear, cam = _frames("clear_noon")
    night, ncam = _frames("night")
    gain = ncam.fx.rayfx[..., 1]  # headlight gain on each ray's ground point
    cone = np.isfinite(cam.tg) & (gain > 0.4)
    dark = np.isfinite(cam.tg) & (gain < 0.01)
    assert cone.sum() > 200 and dark.sum() > 200
    for c, n in zip(clear, night, strict=True):
        lc, ln = _luma(c), _luma(n)
        assert ln.mean() < 0.3 * lc.mean()
        assert ln[cone].mean() > 0.4 * lc[cone].mean()  # the road ahead is lit
        assert ln[dark].mean() < 0.15 * lc[dark].mean()
    # the cone is where the car points: centre-bottom of the image, not the sides
    lit = np.mean([_luma(n) for n in night], axis=0)
    assert lit[100:, 54:74].mean() > 2 * lit[100:, :20].mean()


@pytest.mark.parametrize("name", list(WEATHERS))
def test_each_preset_renders_deterministic_frames_for_a_seed(name):
    def run():
        env = gym.make("TownGym/Town05-v0", weather=name)
        obs, _ = env.reset(seed=11)
        seq = [obs]
        for a in (94, 94, 80, 108):
            seq.append(env.step(a)[0])
        return np.stack(seq)

    first = run()
    assert np.array_equal(first, run())
    if name != "clear_noon":
        clear = gym.make("TownGym/Town05-v0").reset(seed=11)[0]
        assert np.abs(first[0].astype(int) - clear.astype(int)).mean() > 5  # the preset shows


def test_wet_road_is_darker_and_mirrors():
    cloudy, cam = _frames("cloudy")
    wet, wcam = _frames("wet")
    ground = np.isfinite(cam.tg) & (cam.tg < 8)  # the road under the bonnet
    wet_luma = np.mean([_luma(w)[ground].mean() for w in wet])
    assert wet_luma < 0.8 * np.mean([_luma(c)[ground].mean() for c in cloudy])
    # wet frames without reflections would be flat on the far road: the mirror adds sky and walls
    mirror = wcam.fx.rayfx[..., 2]
    assert mirror[np.isfinite(cam.tg) & (cam.tg > 30)].mean() > 0.3


def test_sunset_shadows_are_long():
    """A 10 m box casts its shadow 10 / tan(elevation) m away from the sun, not farther."""
    box = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]])
    scene = SimpleNamespace(verts=box, s_vstart=[0], s_vcount=[4], s_bottom=[0.0], s_height=[10.0])
    town = SimpleNamespace(name="box", bounds=(-50.0, -50.0, 50.0, 50.0))
    el = WEATHERS["sunset"].sun_elevation_deg
    m = shadow_mask(town, scene, 180.0, el)  # sun in the west: shadows point east
    length = 10.0 / np.tan(np.radians(el))

    def at(x, y):
        return m.data[int((y - m.y0) / m.resolution), int((x - m.x0) / m.resolution)]

    assert at(4.0 + 0.8 * length, 2.0) == 255 and at(4.0 + 1.2 * length, 2.0) == 0
    assert at(-3.0, 2.0) == 0  # nothing towards the sun


def test_randomisation_changes_styles_between_episodes_and_repeats_per_seed():
    kw = {"camera": {"randomize_style": True}}

    def episodes(env):
        return [env.reset(seed=5)[0]] + [env.reset()[0] for _ in range(2)]

    env = gym.make("TownGym/Town05-v0", route="R0", **kw)
    a = episodes(env)
    b = episodes(gym.make("TownGym/Town05-v0", route="R0", **kw))
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)  # one seed, one sequence of styles
    # the same start pose each episode (route R0, no start noise): only the appearance changes
    assert np.abs(a[0].astype(int) - a[1].astype(int)).mean() > 3
    assert np.abs(a[1].astype(int) - a[2].astype(int)).mean() > 3
    style = env.unwrapped._observation.renderer.style
    assert style.texture and max(v for _, v in style.texture) > 0.0  # textures are randomised too
    # drawing the styles takes nothing from the env's stream: towns, routes and starts stay put
    plain = gym.make("TownGym/Town05-v0", start_lateral_noise=0.5)
    rand = gym.make("TownGym/Town05-v0", start_lateral_noise=0.5, **kw)
    for env_ in (plain, rand):
        env_.reset(seed=9)
    for _ in range(3):
        assert plain.reset()[1]["route"] == rand.reset()[1]["route"]
        assert plain.unwrapped.ego.y == rand.unwrapped.ego.y


def test_random_weather_draws_a_preset_per_episode_from_the_seed():
    def names(seed):
        env = gym.make("TownGym/Town05-v0", weather="random")
        env.reset(seed=seed)
        out = [env.unwrapped._observation.weather.name]
        for _ in range(5):
            env.reset()
            out.append(env.unwrapped._observation.weather.name)
        return out

    assert names(1) == names(1)
    assert len(set(names(1)) | set(names(2))) >= 3


def test_unknown_weather_is_a_one_line_error_listing_the_presets():
    with pytest.raises(ValueError) as err:
        make_config(weather="rainy")
    msg = str(err.value)
    assert "\n" not in msg and "'rainy'" in msg
    assert all(name in msg for name in WEATHERS) and "random" in msg
