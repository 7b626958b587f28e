"""Does more world-model training teach a checkpoint what its actions do? (docs/dreamer.md, camera check)

Loads a run's checkpoint with its replay (as ``examples/dreamer_diagnostics.py`` does; nothing in
the run directory is written), optionally sets the world model's learning rate and restricts
sampling to the replay's first K steps (the prefill, say), then runs N more updates and prints,
every 100 updates, the action probe's imagined 15-step reward sums (full throttle, full brake,
...) and the reward head's correlation with the paid reward, both on one fixed batch of 16
sequences of 32 steps.

    .venv/bin/python examples/dreamer_update_probe.py runs/cam_hold_s2 --step 15000 --model-lr 1e-3
    .venv/bin/python examples/dreamer_update_probe.py runs/cam_hold_s2 --step 15000 --replay-first 5000
    .venv/bin/python examples/dreamer_update_probe.py runs/cam_rep4_s2 --step 15000 --reward-loss-scale 30

With ``--latent-probe N`` it also runs the latent probe (``diagnostics.latent_probe`` over N
driven episodes: how well the model state gives the lateral offset, heading and speed) before
and after the updates, and prints its R^2 values.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np
import torch
import yaml

sys.path.insert(0, str(Path(__file__).parent))
import dreamer_diagnostics as dd  # noqa: E402

from cli.rundir import RunDir  # noqa: E402
from dreamer_plugin import diagnostics  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", type=Path)
    p.add_argument("--step", type=int, default=None, help="checkpoint step (default: the latest)")
    p.add_argument("--updates", type=int, default=300)
    p.add_argument("--model-lr", type=float, default=None, help="world-model learning rate (default: run's)")
    p.add_argument(
        "--reward-loss-scale", type=float, default=None, help="the reward head's loss weight (default: run's)"
    )
    p.add_argument("--replay-first", type=int, default=None, metavar="K", help="sample the first K steps")
    p.add_argument("--latent-probe", type=int, default=0, metavar="N",
                   help="also the latent probe over N driven episodes, before and after")
    a = p.parse_args()
    torch.set_num_threads(1)
    model, step = dd.load(a.run, a.step)
    if a.model_lr is not None:
        for group in model.model_opt.param_groups:
            group["lr"] = a.model_lr
    if a.reward_loss_scale is not None:
        wm = model.policy.wm
        wm.cfg = dataclasses.replace(wm.cfg, reward_loss_scale=a.reward_loss_scale)
    if a.replay_first is not None:
        rb = model.replay_buffer
        if rb.n_envs != 1 or a.replay_first > int(rb.count[0]):
            raise SystemExit(f"--replay-first {a.replay_first}: the replay holds {rb.count.tolist()} steps")
        if int(rb.total[0]) > rb.cap:
            raise SystemExit("--replay-first needs a replay that has not wrapped around")
        rb.pos[:] = rb.count[:] = a.replay_first

    def probe() -> str:
        torch.manual_seed(0)
        model.replay_buffer.rng = np.random.default_rng(0)
        batch = diagnostics.sample_batch(model, 16, 32)
        sums = diagnostics.action_probe(model, batch, dd.PROBE_ACTIONS, 8, 15)
        corr = diagnostics.summary(diagnostics.predict_batch(model, batch))["reward_corr"]
        return " ".join(f"{k} {v['reward_sum']:.1f}" for k, v in sums.items()) + f" | reward corr {corr:.3f}"

    def latent() -> str:
        if not a.latent_probe:
            return ""
        torch.manual_seed(0)
        lp = dd.latent_summary(model, cfg, a.latent_probe, 60)
        views = {"posterior": lp["posterior"], "embed": lp["embed"],
                 "open loop 4": lp["open_loop"].get("4", {})}
        return " | latent R^2 " + "; ".join(
            f"{view}: " + " ".join(f"{q} {r2:.2f}" for q, r2 in vals.items()) for view, vals in views.items()
        )

    cfg = yaml.safe_load(RunDir(a.run).config.read_text()) or {}

    print(f"step {step}, lr {model.model_opt.param_groups[0]['lr']:g}, "
          f"reward loss scale {model.policy.wm.cfg.reward_loss_scale:g}: before:",
          probe() + latent(), flush=True)
    t0 = time.process_time()
    for i in range(1, a.updates + 1):
        torch.manual_seed(1000 + i)
        model.replay_buffer.rng = np.random.default_rng(1000 + i)
        model.train_step()
        if i % 100 == 0 or i == a.updates:
            last = latent() if i == a.updates else ""
            print(f"{i} updates ({time.process_time() - t0:.0f} CPU s):", probe() + last, flush=True)


if __name__ == "__main__":
    main()
