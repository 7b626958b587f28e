"""The package as a user gets it: ``python -m build`` makes a wheel and an sdist that hold every data
file and pass ``twine check``, and the wheel installed without extras runs the camera env with no
torch, SB3, OpenCLIP or Ray, while the CLI's agent commands name the extra they need.

The light-install test is slow (3 min here at load 12 on 2 cores) and needs the package index: it
makes a fresh venv (no ``--system-site-packages``: the shared venv's torch must stay invisible),
builds the wheel in build's isolated environment and lets pip resolve the base dependencies, as
``pip install town-gym`` does. ``.ci/run`` runs it as a step of its own.
"""

import ast
import os
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest
from packaging.requirements import Requirement

import town_gym
from cli.main import EXTRA_OF_MODULE

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("town_gym", "dreamer_plugin", "cli")
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def _run(cmd, timeout, **kw):
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kw)
    assert res.returncode == 0, f"{cmd[:4]} failed:\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}"
    return res


def _source_files() -> list[str]:
    """The repository's files as a commit would hold them (tracked and untracked, less the ignored)."""
    out = _run(["git", "ls-files", "-co", "--exclude-standard"], 60, cwd=ROOT).stdout.split("\n")
    return [f for f in out if f and (ROOT / f).is_file()]


def _build(tmp: Path, *options: str) -> tuple[list[str], list[Path]]:
    """``python -m build OPTIONS`` of a copy of the source tree into ``tmp``: the tree's files and
    the built files. (A build in place would leave an egg-info folder in the checkout, which
    PYTHONPATH users, pip included, then take for an installed town-gym.)"""
    src, out = tmp / "src", tmp / "dist"
    files = _source_files()
    for f in files:
        (src / f).parent.mkdir(parents=True, exist_ok=True)
        (src / f).write_bytes((ROOT / f).read_bytes())
    _run([sys.executable, "-m", "build", *options, "--outdir", str(out), str(src)], 600)
    return files, sorted(out.iterdir())


@pytest.fixture(scope="module")
def dists(tmp_path_factory):
    """The sdist, and the wheel built from it, with this venv's setuptools (no index needed)."""
    files, built = _build(tmp_path_factory.mktemp("build"), "--no-isolation")
    (wheel,), (sdist,) = [p for p in built if p.suffix == ".whl"], [p for p in built if p.suffix == ".gz"]
    return files, wheel, sdist


def test_wheel_and_sdist_hold_every_data_file_and_pass_twine(dists):
    files, wheel, sdist = dists
    data = [f for f in files if f.split("/")[0] in PACKAGES and not f.endswith(".py")]
    assert any(f.endswith(".xodr.gz") for f in data) and any(f.endswith("LICENSE") for f in data), data
    assert {"town_gym/py.typed", "dreamer_plugin/py.typed"} <= set(data)
    with zipfile.ZipFile(wheel) as z:
        in_wheel = set(z.namelist())
        meta = z.read(f"town_gym-{town_gym.__version__}.dist-info/METADATA").decode()
    assert not [f for f in data if f not in in_wheel], "package data missing from the wheel"
    assert not [f for f in files if f.split("/")[0] in PACKAGES and f not in in_wheel]
    assert f"\nVersion: {town_gym.__version__}\n" in meta  # the one version, read from town_gym
    with tarfile.open(sdist) as t:
        top = f"town_gym-{town_gym.__version__}/"
        in_sdist = {n.removeprefix(top) for n in t.getnames()}
    # The sdist also holds the tests with their reference data, the docs and the examples.
    wanted = [f for f in files if f.split("/")[0] in (*PACKAGES, "tests", "docs", "examples")]
    assert not [f for f in wanted if f not in in_sdist], "files missing from the sdist"
    assert {"Makefile", "mkdocs.yml", "README.md", "pyproject.toml"} <= in_sdist
    res = _run([sys.executable, "-m", "twine", "check", "--strict", str(wheel), str(sdist)], 120)
    assert res.stdout.count("PASSED") == 2, res.stdout


def _heavy_distributions() -> set[str]:
    """The distributions of the agents and ray extras (and the extras they include)."""
    extras = PYPROJECT["project"]["optional-dependencies"]
    names, todo, seen = set(), ["agents", "ray"], set()
    while todo:
        extra = todo.pop()
        seen.add(extra)
        for req in map(Requirement, extras[extra]):
            if req.name == "town-gym":
                todo += [e for e in req.extras if e not in seen]
            else:
                names.add(req.name)
    return names


def test_base_dependencies_leave_out_the_agents_and_ray():
    base = {Requirement(r).name for r in PYPROJECT["project"]["dependencies"]}
    heavy = _heavy_distributions()
    assert {"torch", "stable-baselines3", "open-clip-torch", "ray", "moviepy"} <= heavy
    assert not base & heavy, base & heavy


def test_town_gym_never_imports_a_module_of_the_agents_or_ray_extras():
    """Anywhere in town_gym, lazy imports included: the environment must run on the base install."""

    heavy = {m for m, extra in EXTRA_OF_MODULE.items() if extra in ("agents", "ray")}
    found = []
    for path in sorted((ROOT / "town_gym").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module or ""]
            where = f"{path.relative_to(ROOT)}:{getattr(node, 'lineno', 0)}"
            found += [f"{where} {n}" for n in names if n.split(".")[0] in heavy]
    assert not found, found


LIGHT_SCRIPT = """
import importlib.metadata as md, importlib.util, sys
import gymnasium as gym
import town_gym
assert town_gym.__file__.startswith(sys.prefix), town_gym.__file__  # the wheel, not the checkout
env = gym.make("TownGym/Town03-v0")  # the default camera observation
obs, info = env.reset(seed=0)
for _ in range(3):
    obs, reward, terminated, truncated, info = env.step(3 * 21 + 15)
assert obs.shape == (128, 128, 3) and obs.dtype.name == "uint8" and obs.std() > 0, (obs.shape, obs.std())
installed = []
for name in sys.argv[1].split(","):
    try:
        md.distribution(name)
        installed.append(name)
    except md.PackageNotFoundError:
        pass
assert not installed, installed
for module in ("torch", "stable_baselines3", "open_clip", "ray"):
    assert importlib.util.find_spec(module) is None, module
print("stepped", info["termination"], town_gym.__version__)
"""


@pytest.mark.slow
def test_wheel_without_extras_steps_the_camera_env_and_names_the_agents_extra(tmp_path):
    _, (wheel,) = _build(tmp_path / "build", "--wheel")  # build-system.requires from the index
    venv = tmp_path / "venv"
    py, bindir = venv / "bin" / "python", venv / "bin"
    # Nothing of the checkout or of the shared venv on the path: the venv sees only what pip put there.
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PATH"] = f"{bindir}{os.pathsep}{env['PATH']}"
    _run([sys.executable, "-m", "venv", str(venv)], 300, env=env)
    _run([str(py), "-m", "pip", "install", "-q", "--no-compile", str(wheel)], 600, cwd=tmp_path, env=env)
    res = _run(
        [str(py), "-c", LIGHT_SCRIPT, ",".join(sorted(_heavy_distributions()))], 600, cwd=tmp_path, env=env
    )
    assert "stepped" in res.stdout and town_gym.__version__ in res.stdout, res.stdout

    listing = _run([str(bindir / "town-gym"), "list"], 300, cwd=tmp_path, env=env).stdout
    assert "TownGym/Town03-v0" in listing
    hint = "needs the agents extra: pip install 'town-gym[agents]'"
    assert any(line.split()[:2] == ["ppo", "unavailable:"] and hint in line for line in listing.splitlines())
    out = tmp_path / "run"
    res = subprocess.run(
        [str(bindir / "town-gym"), "train", "--algo", "ppo", "--budget", "debug", "--out", str(out)],
        capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env,
    )
    assert res.returncode == 1, res
    assert res.stderr.strip() == f"Error: town-gym train {hint}"
    assert not out.exists()
