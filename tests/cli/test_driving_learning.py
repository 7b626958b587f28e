"""Slow learning check: a Dreamer variant learns to drive the source towns on a CPU budget.

`town-gym train --algo dreamer_std --preset cpu_state`: the privileged state vector, the learner's
`debug` size, train ratio 64 (one 16 x 32 update per 8 env steps), 100,000 env steps (about 12,400
updates, 1.5-2 hours of one core), source-town validation every 5,000 steps on 12 episodes with
the protocol's start noise. The check is issue 10's: the selected checkpoint's source-town
validation success is at least 50 %. The recorded run (seed 0: 50 % at 50,000 steps, 100 % from
70,000 on, 1.8 h of one core), its curve and what it took are in docs/dreamer.md ("Driving check").
"""

import json

import pytest
from click.testing import CliRunner

from cli.main import cli


@pytest.mark.slow
def test_dreamer_std_learns_to_drive_at_cpu_state(tmp_path):
    out = tmp_path / "dreamer_std"
    args = ["train", "--algo", "dreamer_std", "--preset", "cpu_state", "--seed", "0", "--out", str(out),
            "--no-progress"]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, f"{res.output}\n{res.exception!r}"
    selection = json.loads((out / "selection.json").read_text())
    assert selection["success_pct"] >= 50.0, (
        f"best source-town validation success {selection['success_pct']:.1f}% at step "
        f"{selection['selected_step']} (see {out / 'selection.csv'})"
    )
