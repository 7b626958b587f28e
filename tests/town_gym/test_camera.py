"""Camera geometry, raster cache, styles and determinism on small towns built from the dataclasses."""

import math
import os
from dataclasses import replace

import numpy as np
import pytest
from highway_env.road.lane import StraightLane
from highway_env.road.road import RoadNetwork

from town_gym.road.town import TWO_LINE_MARKINGS, Ceiling, Marking, Structure, Surface, Town
from town_gym.views.camera import raster as raster_module
from town_gym.views.camera.config import CameraConfig, make_camera_config
from town_gym.views.camera.projection import ground_row, horizon_row, project_vehicle, project_world
from town_gym.views.camera.raster import CLASS_INDEX, RasterParams, load_or_build_raster
from town_gym.views.camera.renderer import BirdviewRenderer, CameraRenderer
from town_gym.views.camera.style import STYLES, randomize_style, town_style

LANE = 3.5
EGO_Y = -LANE / 2  # the ego drives east in the right-hand lane next to the centre line


def rect(x0, y0, x1, y1):
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)


def make_town(
    structures=(), ceilings=(), length=800.0, name="StraightTown", marking_width=0.15, markings=True
):
    """A long straight two-lane-per-direction road running east from x = -50."""
    net = RoadNetwork()
    for i in range(2):
        net.add_lane(
            "a", "b", StraightLane([-50, -LANE / 2 - LANE * i], [length, -LANE / 2 - LANE * i], width=LANE)
        )
        net.add_lane(
            "b", "a", StraightLane([length, LANE / 2 + LANE * i], [-50, LANE / 2 + LANE * i], width=LANE)
        )
    surfaces = [
        Surface("grass", rect(-60, -80, length + 10, 80)),
        Surface("road", rect(-50, -7, length, 7)),
        Surface("sidewalk", rect(-50, 7, length, 10)),
        Surface("sidewalk", rect(-50, -10, length, -7)),
    ]
    markings = [
        Marking("double_yellow", np.array([[-50, 0.0], [length, 0.0]]), 0.3),
        Marking("solid_white", np.array([[-50, 2 * LANE], [length, 2 * LANE]]), marking_width),
        Marking("solid_white", np.array([[-50, -2 * LANE], [length, -2 * LANE]]), marking_width),
    ]
    if not markings:
        markings = []
    return Town(
        name,
        None,
        net,
        surfaces,
        markings,
        structures,
        ceilings,
        [],
        bounds=(-60.0, -80.0, length + 10, 80.0),
    )


@pytest.fixture(scope="module")
def plain():
    town = make_town()
    return town, load_or_build_raster(town, cache=False)


def render(town, raster, cfg=None, style=None, pose=(0.0, EGO_Y, 0.0), vehicles=None):
    cam = CameraRenderer(town, raster, cfg or CameraConfig(), style or town_style("Town05"))
    return cam.render(*pose, vehicles=vehicles), cam


def is_sky(cam, img):
    """Pixels whose colour is the precomputed sky colour of their ray (supersample 1)."""
    return np.all(np.abs(img.astype(int) - cam.sky.astype(int)) <= 1, axis=-1)


def test_config_defaults_and_unknown_keys():
    cfg = CameraConfig()
    assert (cfg.x, cfg.z, cfg.pitch_deg, cfg.hfov_deg, cfg.width, cfg.height) == (
        1.5,
        1.6,
        -5.0,
        110.0,
        128,
        128,
    )
    assert cfg.focal == pytest.approx(64 / math.tan(math.radians(55)))
    with pytest.raises(ValueError, match="valid keys"):
        make_camera_config(fov=90)
    with pytest.raises(ValueError, match="hfov"):
        make_camera_config(hfov_deg=200)


def test_projection_formulas():
    cfg = CameraConfig()
    f = cfg.focal
    # straight ahead on the ground: ground_row equals the general projection
    for d in (3.0, 10.0, 50.0):
        u, v, depth = project_vehicle(np.array([[cfg.x + d, 0.0, 0.0]]), cfg)
        assert u[0] == pytest.approx(64.0)
        assert v[0] == pytest.approx(ground_row(d, cfg))
    assert ground_row(1e7, cfg) == pytest.approx(horizon_row(cfg), abs=1e-3)
    assert horizon_row(cfg) == pytest.approx(64 + f * math.tan(math.radians(-5.0)))
    # left of the car is the left of the image; behind the camera is NaN
    u, v, _ = project_vehicle(np.array([[20.0, 3.0, 0.0], [20.0, -3.0, 0.0], [-5.0, 0.0, 0.0]]), cfg)
    assert u[0] < 64 < u[1] and np.isnan(u[2])
    # world frame: a car heading north sees a point to the west (x < 0) on its left
    u, _, _ = project_world(np.array([[-3.0, 20.0]]), (0.0, 0.0, math.pi / 2), cfg)
    assert u[0] < 64


@pytest.mark.parametrize("pitch", [-5.0, 0.0, -10.0])
def test_horizon_row_matches_formula(plain, pitch):
    town, raster = plain
    cfg = CameraConfig(pitch_deg=pitch, haze_distance=0.0)
    img, cam = render(town, raster, cfg)
    sky = is_sky(cam, img)
    col = cfg.width // 2
    first_ground = int(np.argmin(sky[:, col]))
    expected = math.floor(horizon_row(cfg) - 0.5) + 1  # first row whose centre is below the horizon
    assert sky[:first_ground, col].all() and not sky[first_ground:, col].any()
    assert first_ground == expected


def test_marking_lands_in_predicted_column():
    town = make_town(marking_width=0.6)
    raster = load_or_build_raster(town, cache=False)
    # sample level 0 everywhere: the geometry is checked without the mip filter's texel quantisation
    cfg = CameraConfig(mip_bias=-8.0)
    img, _ = render(town, raster, cfg)
    bare = make_town(markings=False)
    plain_img, _ = render(bare, load_or_build_raster(bare, cache=False), cfg)
    lum = np.abs(img.astype(float) - plain_img.astype(float)).sum(axis=-1)  # where the markings are
    for d in (6.0, 9.0, 12.0):
        row = int(math.floor(ground_row(d, cfg)))
        for lateral in (2 * LANE, -2 * LANE):  # the solid white edge lines, left and right
            # ground point seen at the centre of that row, at the marking's lateral offset
            v_c = row + 0.5
            up = -(v_c - cfg.height / 2) / cfg.focal
            p = math.radians(cfg.pitch_deg)
            dz = math.sin(p) + up * math.cos(p)
            dx = math.cos(p) - up * math.sin(p)
            dist = cfg.z / -dz * dx
            u, _, _ = project_vehicle(np.array([[cfg.x + dist, lateral - EGO_Y, 0.0]]), cfg)
            lo, hi = (0, 64) if lateral > 0 else (64, 128)
            seg = lum[row, lo:hi]
            got = lo + float(np.sum(seg * (np.arange(hi - lo) + 0.5)) / np.sum(seg))  # centre of the marking
            assert abs(got - u[0]) <= 1.0, (d, lateral, got, u[0])
    # the double yellow centre line is left of the ego, hence left of the image centre
    row = int(ground_row(8.0, cfg))
    yellow = (img[row, :, 0].astype(int) - img[row, :, 2].astype(int)) > 40
    assert yellow[:64].any() and not yellow[64:].any()


def test_structure_on_left_appears_in_left_half():
    town = make_town(structures=[Structure("building", rect(20, 10, 40, 30), 15.0)])
    raster = load_or_build_raster(town, cache=False)
    img, cam = render(town, raster)
    above = ~is_sky(cam, img)[: int(horizon_row(cam.cfg)) - 1]
    assert above[:, :64].sum() > 50 and above[:, 64:].sum() == 0
    # mirrored check: turned around (heading west, on the other side), the building is on the right
    img2, cam2 = render(town, raster, pose=(60.0, -EGO_Y, math.pi))
    above2 = ~is_sky(cam2, img2)[: int(horizon_row(cam2.cfg)) - 1]
    assert above2[:, 64:].sum() > 50 and above2[:, :64].sum() == 0


def test_wall_height_in_perspective():
    d, height = 60.0, 12.0
    town = make_town(structures=[Structure("wall", rect(d, -30, d + 2, 30), height)])
    raster = load_or_build_raster(town, cache=False)
    cfg = CameraConfig(haze_distance=0.0)
    img, cam = render(town, raster, cfg)
    col = 64
    sky = is_sky(cam, img)[:, col]
    # the wall's front face is at x = d in the world; the car centre is at x = 0
    _, v_top, _ = project_vehicle(np.array([[d, 0.0, height]]), cfg)
    first_wall = int(np.argmin(sky))
    assert first_wall == math.floor(v_top[0] - 0.5) + 1
    wall_color = img[first_wall + 1, col].astype(int)
    v_base = ground_row(d - cfg.x, cfg)
    below = int(math.floor(v_base - 0.5)) + 2
    assert np.abs(img[below, col].astype(int) - wall_color).sum() > 30  # ground below the wall base
    assert np.abs(img[below - 3, col].astype(int) - wall_color).sum() < 30  # wall just above it


def test_solid_broken_yellow_is_solid_on_the_left_and_dashed_on_the_right():
    base = make_town()
    line = Marking("solid_broken_yellow", np.array([[-50.0, 0.0], [150.0, 0.0]]), 0.45)
    town = Town("Marks", None, base.network, base.surfaces, [line], [], [], [], bounds=base.bounds)
    raster = load_or_build_raster(town, cache=False)
    xs = np.arange(0.0, 60.0, 0.1)
    left = raster.classes_at(xs, np.full_like(xs, 0.15))
    right = raster.classes_at(xs, np.full_like(xs, -0.15))
    assert set(left.tolist()) == {CLASS_INDEX["solid_yellow"]}
    dashes = right == CLASS_INDEX["broken_yellow"]
    assert 0.3 < dashes.mean() < 0.7 and set(right[~dashes].tolist()) == {CLASS_INDEX["road"]}
    # the raster draws every two-line kind of the town model as two lines
    assert set(raster_module._TWO_LINES) == TWO_LINE_MARKINGS


def test_ceiling_and_vehicle_visible():
    town = make_town(
        structures=[
            Structure("tunnel_wall", rect(40, 7, 120, 8), 6.0),
            Structure("tunnel_wall", rect(40, -8, 120, -7), 6.0),
        ],
        ceilings=[Ceiling(rect(40, -8, 120, 8), 5.5)],
    )
    raster = load_or_build_raster(town, cache=False)
    img, cam = render(town, raster, pose=(60.0, EGO_Y, 0.0))
    assert not is_sky(cam, img)[:20].any()  # inside the tunnel the roof hides the sky
    assert raster.classes_at(np.array([60.0]), np.array([0.0]))[0] == CLASS_INDEX["double_yellow"]
    # a car 12 m ahead in the ego lane covers the image centre below the horizon
    car = np.array([[14.0, EGO_Y, 0.0, 4.7, 2.0]])
    clear, _ = render(town, raster, pose=(0.0, EGO_Y, 0.0))
    with_car, _ = render(town, raster, pose=(0.0, EGO_Y, 0.0), vehicles=car)
    row = int(ground_row(14.0 - 2.35 - 1.5, CameraConfig())) - 2
    assert np.abs(with_car[row, 60:68].astype(int) - clear[row, 60:68].astype(int)).sum() > 200


def test_deterministic_frames(plain):
    town, raster = plain
    a, _ = render(town, raster, pose=(10.0, EGO_Y, 0.1))
    b, _ = render(town, raster, pose=(10.0, EGO_Y, 0.1))
    assert np.array_equal(a, b)
    s1 = randomize_style(town_style("Town05"), np.random.default_rng(3))
    s2 = randomize_style(town_style("Town05"), np.random.default_rng(3))
    s3 = randomize_style(town_style("Town05"), np.random.default_rng(4))
    assert s1 == s2 and s1 != s3
    assert np.array_equal(render(town, raster, style=s1)[0], render(town, raster, style=s2)[0])
    assert not np.array_equal(render(town, raster, style=s1)[0], render(town, raster, style=s3)[0])


def test_styles_differ_between_towns(plain):
    town, raster = plain
    names = ["Town03", "Town04", "Town05", "Town06"]
    assert set(names) <= set(STYLES)
    pals = {n: town_style(n).palette() for n in names}
    frames = {n: render(town, raster, style=town_style(n))[0].astype(int) for n in names}
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert np.abs(pals[a] - pals[b]).sum() > 100
            assert np.abs(frames[a] - frames[b]).mean() > 3


def test_supersampling_and_mip_keep_far_markings_stable(plain):
    town, raster = plain
    cfg = CameraConfig()
    far = slice(int(horizon_row(cfg)) + 1, int(horizon_row(cfg)) + 8)
    frames = [
        render(town, raster, cfg, pose=(x, EGO_Y, 0.0))[0][far].astype(float) for x in np.arange(0, 3, 0.25)
    ]
    flicker = np.mean([np.abs(frames[k + 1] - frames[k]).mean() for k in range(len(frames) - 1)])
    assert flicker < 4.0  # the far field barely changes when the car moves a few centimetres
    img2, _ = render(town, raster, replace(cfg, supersample=2))
    assert img2.shape == (128, 128, 3)


def test_raster_cache_round_trip(tmp_path, monkeypatch):
    town = make_town(structures=[Structure("building", rect(20, 10, 40, 30), 15.0)])
    params = RasterParams(resolution=0.2)
    monkeypatch.setenv("TOWN_GYM_CACHE", str(tmp_path))
    built = load_or_build_raster(town, params)
    files = sorted(os.listdir(tmp_path / "raster"))
    assert len(files) == 2 and not any(f.endswith(".tmp") for f in files)
    loaded = load_or_build_raster(town, params)
    assert loaded.key == built.key and loaded.path == built.path
    assert isinstance(np.load(loaded.path, mmap_mode="r"), np.memmap)
    assert np.array_equal(np.asarray(loaded.data), np.asarray(built.data))
    assert not loaded.data.flags.writeable
    memory = load_or_build_raster(town, params, cache=False)
    assert np.array_equal(memory.data, np.asarray(loaded.data))
    other = make_town(structures=[Structure("building", rect(20, 10, 41, 30), 15.0)])
    assert load_or_build_raster(other, params).key != built.key
    for k in range(5):  # older geometries of a town are pruned from the cache
        load_or_build_raster(
            make_town(structures=[Structure("building", rect(20, 10, 42 + k, 30), 15.0)]), params
        )
    assert len(list((tmp_path / "raster").glob("StraightTown-*.npy"))) == 3
    assert loaded.classes_at(np.array([30.0, 0.0]), np.array([20.0, -5.0])).tolist() == [
        CLASS_INDEX["building"],
        CLASS_INDEX["road"],
    ]


def test_birdview_orientation(plain):
    town, raster = plain
    cfg = CameraConfig()
    bv = BirdviewRenderer(raster, cfg, town_style("Town05"))
    img = bv.render(0.0, EGO_Y, 0.0, 4.7, 2.1)
    assert img.shape == (cfg.birdview_height, cfg.birdview_width, 3)
    # the double yellow centre line (1.75 m to the car's left) is left of the image centre
    row = 20
    yellow = (img[row, :, 0].astype(int) - img[row, :, 2].astype(int)) > 40
    cols = np.nonzero(yellow)[0]
    expected = cfg.birdview_width / 2 - (LANE / 2) / cfg.birdview_resolution
    assert len(cols) and abs(cols.mean() + 0.5 - expected) <= 1.5


def test_low_barrier_visible_far_along_the_road():
    barrier = Structure("barrier", rect(5, -7.6, 300, -7.2), 0.9)
    town = make_town(structures=[barrier])
    bare = make_town()
    cfg = CameraConfig(haze_distance=0.0)
    img, _ = render(town, load_or_build_raster(town, cache=False), cfg)
    ref, _ = render(bare, load_or_build_raster(bare, cache=False), cfg)
    changed = np.abs(img.astype(int) - ref.astype(int)).sum(axis=-1) > 30
    for d in (10.0, 30.0, 80.0):
        # the barrier's top edge at forward distance d, on the right of the image
        u, v, _ = project_vehicle(np.array([[d, -7.4 - EGO_Y, 0.9]]), cfg)
        row, col = int(v[0]), int(u[0])
        assert col > 64 and changed[row - 1 : row + 2, col - 2 : col + 3].any(), d
