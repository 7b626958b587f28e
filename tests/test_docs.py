"""The docs site: the quickstart's code runs as written, and the site builds with ``--strict`` and no
network (mkdocs-material fetches no fonts or assets; the pages link no external script, style or
image).

Both are slow (the quickstart trains PPO on the state and on the camera, records a video and runs
an async vector env: 75 s to 6 min here at load 12-14 on 2 cores); ``make test-package`` runs them,
and so does CI.
"""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
QUICKSTART = ROOT / "docs" / "quickstart.md"
BUDGET = re.compile(r"total_timesteps=[\d_]+")


def python_blocks(page: Path) -> list[str]:
    """The page's ```python blocks, in order."""
    return re.findall(r"^```python\n(.*?)^```$", page.read_text(), flags=re.M | re.S)


def _env() -> dict[str, str]:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


@pytest.mark.slow
def test_quickstart_blocks_run_in_order_with_one_rollout_budgets(tmp_path):
    blocks = python_blocks(QUICKSTART)
    code = "\n".join(blocks)
    learns = code.count(".learn(")
    assert len(blocks) >= 9 and learns == 3, (len(blocks), learns)
    # Each learn() runs one rollout (SB3 collects n_steps x n_envs before it checks the budget).
    short, cuts = BUDGET.subn("total_timesteps=1", code)
    assert cuts == learns, "every learn() of the quickstart names its budget as total_timesteps=N"
    res = subprocess.run(
        [sys.executable, "-c", short], capture_output=True, text=True, timeout=900, cwd=tmp_path, env=_env()
    )
    assert res.returncode == 0, res.stderr[-4000:]
    printed = res.stdout.splitlines()
    assert printed[0] == "(28,) Discrete(147)" and printed[2] == "78 (0.0, 0.5, 0.0)", printed
    assert "(4, 128, 128, 1)" in printed[3] and printed[4] == "(2, 28) (2,)", printed
    for saved in ("ppo_state.zip", "sac_state.zip", "ppo_camera.zip", "videos/rl-video-episode-0.mp4"):
        assert (tmp_path / saved).stat().st_size > 0, saved


def _no_network_prefix() -> list[str]:
    """``unshare -rn``: the command runs in a network namespace of its own, with no interface up."""
    if shutil.which("unshare") is None or subprocess.run(["unshare", "-rn", "true"]).returncode != 0:
        pytest.skip("unshare -rn cannot make a network namespace here")
    return ["unshare", "-rn"]


@pytest.mark.slow
def test_site_builds_strict_with_no_network_and_links_no_external_asset(tmp_path):
    site = tmp_path / "site"
    mkdocs = [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)]
    res = subprocess.run(
        _no_network_prefix() + mkdocs, capture_output=True, text=True, timeout=600, cwd=ROOT, env=_env()
    )
    assert res.returncode == 0, res.stderr[-4000:]
    pages = {p.relative_to(site).as_posix(): p.read_text() for p in site.rglob("*.html")}
    for page in ("index.html", "quickstart/index.html", "api/town_gym/index.html", "api/cli/index.html"):
        assert page in pages, sorted(pages)
    assert "TownDrivingEnv" in pages["api/town_gym/index.html"]
    assert "DreamerV3" in pages["api/dreamer_plugin/index.html"]
    assert "get_algorithm" in pages["api/cli/index.html"]
    external = re.compile(r"<(?:script|link|img|iframe)\b[^>]*(?:src|href)=\"(?:https?:)?//", re.I)
    assert not {name for name, html in pages.items() if external.search(html)}
    assert not [name for name, html in pages.items() if re.search(r":(?:mod|class|func|meth):<code>", html)]
