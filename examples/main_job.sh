#!/usr/bin/env bash
# The README's main job: train the paper's method (sem_adv_aux) on a CPU budget that finishes in a
# few minutes, evaluate it zero-shot on the held-out towns beside the privileged route follower, and
# write the report. Equivalent to `town-gym demo`; any `town-gym demo` option can be appended.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
exec "$PY" -m cli.main demo --out "${OUT:-runs/demo}" "$@"
