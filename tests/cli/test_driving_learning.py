"""Slow learning checks: the Dreamer variants learn to drive the source towns on a CPU budget.

`town-gym train --algo dreamer_std --budget cpu_state`: the privileged state vector, the learner's
`debug` size, train ratio 64 (one 16 x 32 update per 8 env steps), 100,000 env steps (about 12,400
updates, 1.5-2 hours of one core), source-town validation every 5,000 steps on 12 episodes with
the protocol's start noise. `sem_adv_aux` runs the same budget with its world model on the state
vector and the camera frame feeding only OpenCLIP (the paper's semantic and adversarial
auxiliaries on top; 3-4x the cost per env step, 3.7 hours of the 2-core machine as timed). The
check: the selected checkpoint's source-town validation success is at least 50 %.
The recorded runs (seed 0: dreamer_std 100 % from 70,000 steps on, sem_adv_aux 100 % from 65,000),
their curves and what they took are in docs/dreamer.md ("Driving check").
"""

import json

import pytest
from click.testing import CliRunner

from cli.main import cli

STATE_WORLD_MODEL = ["--set", "env.observation=dict", "--set", "algo.encoder_keys=state",
                     "--set", "algo.decoder_keys=state"]  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize(
    ("algo", "extra"),
    [("dreamer_std", []), ("sem_adv_aux", STATE_WORLD_MODEL)],
    ids=["dreamer_std", "sem_adv_aux"],
)
def test_dreamer_variant_learns_to_drive_at_cpu_state(tmp_path, algo, extra):
    out = tmp_path / algo
    # on the built-in towns, where the bound was measured (docs/dreamer.md, "Driving check")
    args = ["train", "--algo", algo, "--budget", "cpu_state", "--seed", "0", "--out", str(out),
            "--set", "env.map=builtin"]  # fmt: skip
    res = CliRunner().invoke(cli, [*args, "--no-progress", *extra])
    assert res.exit_code == 0, f"{res.output}\n{res.exception!r}"
    selection = json.loads((out / "selection.json").read_text())
    assert selection["success_pct"] >= 50.0, (
        f"{algo}: best source-town validation success {selection['success_pct']:.1f}% at step "
        f"{selection['selected_step']} (see {out / 'selection.csv'})"
    )
