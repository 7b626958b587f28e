"""Every built town renders sane camera, bird's-eye and env frames along all six routes."""

import numpy as np
import pytest

from town_gym.config import make_config
from town_gym.towns import TOWN_NAMES, get_town
from town_gym.views.camera.observation import BirdviewObservation, CameraObservation, DictObservation
from town_gym.views.step_view import view_at_rest


@pytest.mark.parametrize("name", TOWN_NAMES)
def test_town_renders_along_every_route(name):
    town = get_town(name)
    cfg = make_config(towns=name, observation="state")
    cam, bev = CameraObservation(cfg), BirdviewObservation(cfg)
    first = next(iter(town.routes.values()))
    start = view_at_rest(town, first, *first.start)
    cam.reset(start, np.random.default_rng(0))
    bev.reset(start, np.random.default_rng(0))
    assert set(town.routes) == {"R0", "R1", "R2", "R3", "R4", "R5"}
    for route in town.routes.values():
        for i in np.linspace(0, len(route.path) - 1, 8).astype(int):
            x, y = route.path[i]
            view = view_at_rest(town, route, float(x), float(y), float(route.heading[i]))
            img = cam.observe(view)
            assert img.shape == (128, 128, 3) and img.dtype == np.uint8
            assert img.std() > 8, (route.name, i)  # not blank
            assert len(np.unique(img.reshape(-1, 3), axis=0)) > 20, (route.name, i)
            lower = img[80:].astype(int)
            # the car is on a road: the bottom centre of the image is road-grey, not sky or grass
            centre = lower[:, 48:80].mean(axis=(0, 1))
            assert np.ptp(centre) < 40, (route.name, i, centre)
            top = bev.observe(view)
            assert top.std() > 5
    assert cam.space().contains(img)


def test_dict_observation_space_and_determinism():
    town = get_town("Town05")
    cfg = make_config(towns="Town05", camera={"randomize_style": True})
    a, b = CameraObservation(cfg), CameraObservation(cfg)
    route = town.routes["R0"]
    view = view_at_rest(town, route, *route.start)
    a.reset(view, np.random.default_rng(7))
    b.reset(view, np.random.default_rng(7))
    assert np.array_equal(a.observe(view), b.observe(view))
    d = DictObservation(make_config(towns="Town05"))
    assert set(d.space().spaces) == {"camera", "state"}


def _follow(env, route):
    from town_gym.vehicle.follower import RouteFollower

    obs, _ = env.reset(seed=0, options={"route": route})
    follower = RouteFollower()
    blank = 0
    while True:
        obs, reward, terminated, truncated, info = env.step(follower.act(env.unwrapped))
        blank += int(obs.std() < 5)
        if terminated or truncated:
            return info["episode_metrics"], blank


@pytest.mark.parametrize("name", TOWN_NAMES)
def test_follower_completes_routes_with_camera_on(name):
    import gymnasium as gym

    import town_gym  # noqa: F401

    get_town(name)
    env = gym.make(f"TownGym/{name}-v0", observation="camera")
    assert env.observation_space.shape == (128, 128, 3)
    for route in ("R0", "R1", "R2", "R3", "R4", "R5"):
        ep, blank = _follow(env, route)
        assert ep["termination"] == "goal" and ep["success"], (name, route, ep)
        assert blank == 0


def test_env_camera_frames_repeat_for_a_seed():
    import gymnasium as gym

    import town_gym  # noqa: F401

    get_town("Town05")
    frames = []
    for _ in range(2):
        env = gym.make("TownGym/Town05-v0", observation="camera", camera={"randomize_style": True})
        obs, _ = env.reset(seed=3)
        seq = [obs]
        for a in (94, 94, 80, 108, 94):
            seq.append(env.step(a)[0])
        frames.append(np.stack(seq))
    assert np.array_equal(frames[0], frames[1])
    other = gym.make("TownGym/Town05-v0", observation="camera", camera={"randomize_style": True})
    assert not np.array_equal(other.reset(seed=4)[0], frames[0][0])
