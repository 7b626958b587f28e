"""``import town_gym`` (and using an env) leaves the caller's process environment alone."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

# Gymnasium's own import sets PYGAME_HIDE_SUPPORT_PROMPT="hide" (gymnasium/__init__.py), which every
# Gymnasium user gets; the check starts after it. highway-env's import would set it to "1", which
# town_gym.quiet_highway_env undoes.
SCRIPT = """
import os
import gymnasium as gym
before = dict(os.environ)
import town_gym
env = gym.make("TownGym/Town05-v0", observation="state", render_mode="rgb_array")
env.reset(seed=0)
env.step(0)
frame = env.render()
assert frame.ndim == 3, frame.shape
changed = {k for k in set(before) | set(os.environ) if before.get(k) != os.environ.get(k)}
assert not changed, sorted(changed)
print("ok")
"""


def test_import_and_rgb_rendering_change_no_environment_variable():
    # as on a desktop, and as in a fresh process: this pytest process's imports set pygame's key
    drop = ("SDL_", "PYGAME_HIDE_SUPPORT_PROMPT")
    env = {k: v for k, v in os.environ.items() if not k.startswith(drop)}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    res = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0 and res.stdout.strip().endswith("ok"), res.stderr[-2000:]
