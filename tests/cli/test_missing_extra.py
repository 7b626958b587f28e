"""A command that needs a missing extra says which one in one line, exits 1 and writes nothing.

The light install itself (a fresh venv without the extras) is tested in tests/test_packaging.py;
here the agents' modules are hidden from a subprocess of the dev venv, which is fast.
"""

import importlib.metadata as md
import os
import subprocess
import sys
from pathlib import Path

import pytest
from packaging.requirements import Requirement

from cli.main import EXTRA_OF_MODULE, missing_extra

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[2]
EXTRAS = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]

HIDE = """
import importlib.abc, sys

class NotInstalled(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):  # first in sys.meta_path: as if never installed
        if name in sys.argv[1].split(","):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)

sys.meta_path.insert(0, NotInstalled())
from cli.main import cli
cli(sys.argv[2:], prog_name="town-gym")
"""

AGENTS = "torch,torchvision,open_clip,stable_baselines3,sb3_contrib,tensorboard,scipy,tqdm,rich"


def _run_without(modules: str, args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    cmd = [sys.executable, "-c", HIDE, modules, *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=cwd, env=env)


@pytest.mark.parametrize(
    "args",
    [
        ["train", "--algo", "ppo", "--budget", "debug", "--out", "runs/ppo"],
        ["train", "--algo", "follower", "--out", "runs/follower"],
        ["sweep", "--algos", "ppo", "--seeds", "2", "--out", "runs"],
        ["report", "runs"],
        ["demo", "--out", "runs/demo"],
    ],
)
def test_agent_commands_name_the_agents_extra_and_write_nothing(args, tmp_path):
    res = _run_without(AGENTS, args, tmp_path)
    assert res.returncode == 1, res
    assert res.stderr.strip() == (
        f"Error: town-gym {args[0]} needs the agents extra: pip install 'town-gym[agents]'"
    ), res.stderr
    assert not list(tmp_path.iterdir())


def test_list_names_the_extra_of_each_unavailable_algorithm(tmp_path):
    res = _run_without(AGENTS, ["list"], tmp_path)
    assert res.returncode == 0, res.stderr
    lines = {line.split()[0]: line for line in res.stdout.splitlines() if line.startswith("  ")}
    hint = "unavailable: needs the agents extra: pip install 'town-gym[agents]'"
    for name in ("ppo", "qrdqn"):  # SB3's and sb3-contrib's
        assert hint in lines[name], lines[name]
    unavailable = [line for line in lines.values() if "unavailable:" in line]
    assert len(unavailable) > 2 and all(hint in line for line in unavailable), unavailable  # plugins too
    assert "TownGym/Town03-v0" in res.stdout  # the env-only part still works


def test_missing_extra_follows_the_cause_and_ignores_other_modules():
    try:
        try:
            import stable_baselines3.no_such_module  # noqa: F401
        except ModuleNotFoundError as e:
            assert missing_extra(e) is None  # sb3 is there: its missing submodule is a bug, not an extra
            raise LookupError("cannot load") from ModuleNotFoundError("x", name="ray")
    except LookupError as e:
        assert missing_extra(e) == "ray"
    assert missing_extra(ModuleNotFoundError("x", name="torch")) == "agents"
    assert missing_extra(ModuleNotFoundError("x", name="torch.nn")) is None
    assert missing_extra(ModuleNotFoundError("x", name="numpy")) is None


def _top_level_modules(distribution: str) -> set[str]:
    return {m for m, dists in md.packages_distributions().items() if distribution in dists}


def test_the_module_map_matches_the_extras_of_pyproject():
    """Each distribution of agents, video and ray has its import name in EXTRA_OF_MODULE under its extra."""
    mapped = set()
    for extra in ("agents", "video", "ray"):
        for req in map(Requirement, EXTRAS[extra]):
            if req.name == "town-gym":
                continue
            mods = _top_level_modules(md.distribution(req.name).metadata["Name"]) & set(EXTRA_OF_MODULE)
            assert mods and {EXTRA_OF_MODULE[m] for m in mods} == {extra}, (req.name, mods)
            mapped |= mods
    assert mapped == set(EXTRA_OF_MODULE)
