"""The real CARLA towns as environments: registered ids, the map switch, shipped data, routes."""

from __future__ import annotations

import fnmatch
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import tomllib

import town_gym
from town_gym.routes import (
    MAX_LENGTH,
    MIN_LENGTH,
    MIN_TURN_DEG,
    format_route_file,
    route_file,
    route_turn_deg,
)
from town_gym.towns import get_town
from town_gym.towns.opendrive import CARLA_TOWN_NAMES, CARLA_TOWNS
from town_gym.towns.opendrive.carla_towns import PACKAGE_DATA, find_opendrive

ROOT = Path(__file__).resolve().parents[2]


def test_every_real_town_and_pool_is_registered():
    for name in CARLA_TOWN_NAMES:
        assert town_gym.ENV_TOWNS[f"TownGym/{name}-v0"] == (name,)
        assert f"TownGym/{name}-v0" in gym.registry
    assert town_gym.ENV_TOWNS["TownGym/CarlaSourceTowns-v0"] == ("CarlaTown05", "CarlaTown06")
    assert town_gym.ENV_TOWNS["TownGym/CarlaHeldOutTowns-v0"] == ("CarlaTown03", "CarlaTown04")


def test_the_opendrive_files_ship_in_the_package(monkeypatch):
    """A fresh install finds every town's file in the package, and pyproject ships them."""
    monkeypatch.delenv("TOWN_GYM_OPENDRIVE_DIR", raising=False)
    monkeypatch.delenv("CARLA_ROOT", raising=False)
    for name in CARLA_TOWNS:
        assert find_opendrive(name) == PACKAGE_DATA / f"{name}.xodr.gz"
    assert "MIT License" in (PACKAGE_DATA / "LICENSE").read_text()
    package_data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    # the globs that apply to the importer's package: its own key or the catch-all "*"
    shipped = [g for key in ("*", PACKAGE_DATA.parent.relative_to(ROOT).as_posix().replace("/", "."))
               for g in package_data.get(key, [])]
    files = [p.relative_to(PACKAGE_DATA.parent).as_posix() for p in PACKAGE_DATA.iterdir()]
    assert len(files) == 8 and all(any(fnmatch.fnmatch(f, pat) for pat in shipped) for f in files)
    assert sum(p.stat().st_size for p in PACKAGE_DATA.iterdir()) < 700_000  # bytes


def test_carla_town03_env_runs_with_the_camera():
    env = gym.make("TownGym/CarlaTown03-v0")
    obs, info = env.reset(seed=0)
    assert obs.shape == (128, 128, 3) and obs.dtype == np.uint8 and info["town"] == "CarlaTown03"
    assert info["domain_label"] == -1
    assert obs.std() > 5.0  # a rendered town, not a blank frame
    obs, reward, terminated, truncated, info = env.step(74)
    assert info["town"] == "CarlaTown03" and np.isfinite(reward)
    assert env.unwrapped.town is get_town("CarlaTown03")
    env.close()


def test_default_ids_load_the_real_towns_under_their_names():
    """``TownGym/SourceTowns-v0`` as made, no ``map`` given: CARLA's Town05 and Town06."""
    env = gym.make("TownGym/SourceTowns-v0", observation="state")
    seen = set()
    for seed in range(6):
        _, info = env.reset(seed=seed)
        town = env.unwrapped.town
        assert town.name == f"Carla{info['town']}" and info["town"] in ("Town05", "Town06")
        assert info["domain_label"] == {"Town05": 0, "Town06": 1}[info["town"]]
        _, _, _, _, info = env.step(74)
        assert info["town"] == town.name.removeprefix("Carla")
        seen.add(info["town"])
    assert seen == {"Town05", "Town06"}
    _, info = env.reset(seed=0, options={"town": "Town06", "route": "R3"})
    assert env.unwrapped.town.name == "CarlaTown06"
    assert env.unwrapped.route is get_town("CarlaTown06").routes["R3"]
    env.close()
    for env_id in ("TownGym/Town03-v0", "TownGym/Town04-v0", "TownGym/HeldOutTowns-v0"):
        env = gym.make(env_id, observation="state")
        _, info = env.reset(seed=0)
        assert env.unwrapped.town.name == f"Carla{info['town']}" and info["domain_label"] == -1
        env.close()
    builtin = gym.make("TownGym/Town05-v0", observation="state", map="builtin")
    builtin.reset(seed=0)
    assert builtin.unwrapped.town.name == "Town05" and builtin.unwrapped.town is get_town("Town05")
    builtin.close()
    real = gym.make("TownGym/CarlaTown05-v0", observation="state", map="builtin")  # an explicit real name
    real.reset(seed=0)
    assert real.unwrapped.town.name == "CarlaTown05"
    real.close()


def test_unknown_map_is_a_one_line_error():
    with pytest.raises(ValueError, match=r"^unknown map 'real'; valid maps: \['builtin', 'carla'\]$"):
        gym.make("TownGym/Town05-v0", map="real")


@pytest.mark.parametrize("name", ["CarlaTown03", "CarlaTown04", "CarlaTown05", "CarlaTown06"])
def test_real_town_routes_follow_the_rules(name):
    town = get_town(name)
    assert sorted(town.routes) == [f"R{k}" for k in range(6)]
    for r, route in town.routes.items():
        assert MIN_LENGTH <= route.length <= MAX_LENGTH, (name, r)
        assert route_turn_deg(route) >= MIN_TURN_DEG, (name, r)
        assert route.description and route.tags
    lengths = [route.length for route in town.routes.values()]
    assert 110.0 <= float(np.mean(lengths)) <= 150.0
    assert route_file(name).name == f"carla_{name.removeprefix('Carla').lower()}.yaml"
    assert route_file(name).read_text() == format_route_file(town, town.routes)  # the writer's output
    # the routes turn both ways
    turns = {t for route in town.routes.values() for t in route.tags}
    assert {"left_turn", "right_turn"} <= turns or "curve" in turns


def test_town03_routes_pass_the_roundabout_and_the_five_leg_junction():
    tags = [set(route.tags) for route in get_town("CarlaTown03").routes.values()]
    assert any("roundabout" in t for t in tags) and any("five_leg_junction" in t for t in tags)
    ring = get_town("CarlaTown03").routes
    through = [r for r, route in ring.items() if "roundabout" in route.tags]
    for r in through:  # the path goes around the island (centre (0, 0), about 20 m across)
        d = np.hypot(*ring[r].path.T)
        assert d.min() < 25.0 and d.min() > 5.0, r
    assert math.isfinite(ring["R0"].length)


def test_protocol_runs_on_the_real_towns_by_default(tmp_path):
    """``town-gym train`` with no map setting: validation and held-out evaluation on real geometry."""
    import json

    import yaml
    from click.testing import CliRunner

    from cli.evaluation import make_eval_env
    from cli.main import cli

    out = tmp_path / "follower"
    args = ["train", "--algo", "follower", "--out", str(out)]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output
    cfg = yaml.safe_load((out / "config.yaml").read_text())
    assert cfg["env"]["map"] == "carla"
    res = CliRunner().invoke(cli, ["eval", str(out), "--episodes", "3", "--no-progress"])
    assert res.exit_code == 0, res.output
    aggs = json.loads((out / "eval" / "aggregates.json").read_text())
    assert sorted(aggs) == ["Town03", "Town04"]
    assert all(a["success_pct"] == 100.0 and a["collisions"] == 0 for a in aggs.values())
    env = make_eval_env(cfg)
    env.reset(seed=0, options={"town": "Town04", "route": "R1"})
    assert env.unwrapped.town.name == "CarlaTown04"  # the evaluation drove the real Town04
    env.close()
