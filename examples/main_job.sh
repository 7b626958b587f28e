#!/usr/bin/env bash
# The README's main job: the best trained agent of the model zoo drives the held-out towns beside the
# privileged route follower; writes the report and a video per town (MP4 and GIF). Equivalent to
# `town-gym demo`; any `town-gym demo` option can be appended (`--train`: a short training run instead).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
exec "$PY" -m cli.main demo --out "${OUT:-runs/demo}" "$@"
