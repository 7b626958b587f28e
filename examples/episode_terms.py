"""Where a run's return goes: its checkpoint on the source-town validation episodes, term by term.

For one checkpoint of a run directory (default: the selected one; ``--step N`` another saved
one), or the route follower's run (``town-gym train --algo follower``), this drives the run's
validation episodes (the same fixed list as ``town-gym train``'s validation, ``--episodes`` of
them, actions sampled and seeded per episode as there) and prints,
per episode, how it ended, how far and fast the car went, how far along its route it ended
(``progress_m``) against where the route's first turn begins (``turn_at_m``, the path 20 deg
off its start heading) and its length (``route_m``), and the sum of each reward term
(``info["reward_terms"]``: progress, lateral, heading, ...); then the means over the episodes.
``--csv`` writes the same rows. It answers what a validation row's return and termination counts
cannot: whether a 0 % run loses its return to crawling, to weaving about the lane centre
(``lateral``, ``lateral_speed``) or to the penalties of the way its episodes end. For a
``Discrete`` action space each row also counts the actions taken: how many distinct ones, and the
most used one with its share of the episode's steps (a policy that ignores the frames takes one
action throughout, share 1.0). ``--deterministic`` takes the policy's mode instead of sampling.

    .venv/bin/python examples/episode_terms.py runs/cam_rep4_s2 --step 60000 --episodes 12

    .venv/bin/python examples/episode_terms.py zoo:ppo_camera_carla

Source towns only (the validation environment refuses a held-out town); nothing in the run
directory is written. A zoo agent is driven from its workspace copy (``runs/zoo/NAME``, made on
first use as ``town-gym eval zoo:NAME`` makes it).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import Counter
from pathlib import Path

import gymnasium as gym
import numpy as np

from cli import protocol, registry, zoo
from cli.evaluation import ModelActor, load_selected_actor, run_episode
from cli.rundir import RunDir, atomic_write_csv
from town_gym.angles import wrap_angle
from town_gym.task.reward import TERM_NAMES
from town_gym.vehicle.actions import ACTION_TABLE

#: A route's first turn begins where its path's heading is this far from the start's.
TURN_DEG = 20.0


def first_turn_m(ref, step_m: float = 1.0) -> float:
    """Arc length along the reference path ``ref`` where its first turn begins (``TURN_DEG`` off)."""
    h0, s = ref.heading_at(0.0), 0.0
    while s < ref.goal_progress:
        if abs(wrap_angle(ref.heading_at(s) - h0)) > math.radians(TURN_DEG):
            return s
        s += step_m
    return ref.goal_progress


class TermSums(gym.Wrapper):
    """Sums ``info["reward_terms"]`` over the episode (``sums``), keeps where along the route it ended
    and counts the discrete actions taken (``actions``: index -> steps)."""

    def reset(self, **kwargs):  # noqa: D102
        self.sums: Counter[str] = Counter()
        self.actions: Counter[int] = Counter()
        out = self.env.reset(**kwargs)
        ref = self.env.unwrapped.reference
        self.route_m, self.turn_m, self.progress_m = ref.goal_progress, first_turn_m(ref), 0.0
        return out

    def step(self, action):  # noqa: D102
        out = self.env.step(action)
        if isinstance(self.env.action_space, gym.spaces.Discrete):
            self.actions[int(np.asarray(action).reshape(-1)[0])] += 1
        self.sums.update(out[-1]["reward_terms"])
        self.progress_m = float(out[-1]["progress"])
        return out


def action_use(actions: Counter[int]) -> dict:
    """How varied an episode's discrete actions were: how many distinct ones, the most used one
    (its index, steer and longitudinal command) and its share of the steps; empty for Box actions.

    A policy that ignores its observation takes one action from every frame (share 1.0).
    """
    if not actions:
        return {}
    top, n = actions.most_common(1)[0]
    steer, throttle, brake = ACTION_TABLE[top]
    return {
        "distinct_actions": len(actions),
        "top_action": top,
        "top_steer": float(steer),
        "top_long": round(float(throttle - brake), 1),
        "top_share": round(n / sum(actions.values()), 3),
    }


def episode_rows(
    run: Path | str, step: int | None, episodes: int, deterministic: bool | None = None
) -> tuple[int, list[dict]]:
    """The checkpoint's step and one row per validation episode (termination, distance, term sums).

    ``deterministic``: take the policy's mode (True) or sample (False); None keeps the run's own
    validation setting (``deterministic_validation``).
    """
    rd = zoo.workspace(str(run)) if zoo.is_zoo(run) else RunDir(run)
    cfg = rd.read_config()
    if deterministic is None:
        deterministic = bool(cfg.get("deterministic_validation", False))
    if step is None:  # the selected checkpoint, a zoo agent's weights or the follower, as `eval` loads them
        actor, step = load_selected_actor(rd, cfg, "cpu", deterministic=deterministic)
    else:
        path = rd.checkpoint(step)
        if not path.is_file():
            raise SystemExit(f"{run}: no checkpoint of step {step}; saved steps: {rd.checkpoint_steps()}")
        model = registry.get_algorithm(cfg["algo"]).load().load(str(path), device="cpu")
        actor = ModelActor(model, deterministic=deterministic)
    env = protocol.make_validation_env(cfg)
    env = TermSums(env)
    rows = []
    for spec in protocol.validation_episodes(
        episodes, int(cfg.get("validation_seed", protocol.VALIDATION_SEED))
    ):
        rec = run_episode(env, actor, spec)  # the validation's own episode loop (seeding, RNG kept)
        rows.append(
            {
                "town": spec.town,
                "route": spec.route,
                "termination": rec["termination"],
                "steps": rec["steps"],
                "distance_m": round(rec["distance_m"], 1),
                "mean_speed_kmh": round(rec["mean_speed_kmh"], 1),
                "progress_m": round(env.progress_m, 1),
                "turn_at_m": round(env.turn_m, 1),
                "route_m": round(env.route_m, 1),
                **{t: round(env.sums[t], 1) for t in TERM_NAMES},
                "return": round(rec["return"], 1),
                **action_use(env.actions),
            }
        )
    env.close()
    return step, rows


def main(argv: list[str] | None = None) -> None:  # noqa: D103
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("run", help="run directory, or a zoo agent (zoo:NAME)")
    p.add_argument("--step", type=int, default=None, help="checkpoint step (default: the selected one)")
    p.add_argument("--episodes", type=int, default=12, help="validation episodes [12]")
    p.add_argument("--csv", type=Path, default=None, help="write the rows here")
    p.add_argument(
        "--deterministic",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="the policy's mode (--deterministic) or sampled actions (--no-deterministic); "
        "default: the run's validation setting",
    )
    a = p.parse_args(argv)
    run = a.run if zoo.is_zoo(a.run) else Path(a.run)
    step, rows = episode_rows(run, a.step, a.episodes, a.deterministic)
    shown = [t for t in TERM_NAMES if any(abs(r[t]) >= 0.5 for r in rows)]
    print(f"{a.run} step {step}: {protocol.termination_counts(rows)}")
    cols = [
        "town",
        "route",
        "termination",
        "steps",
        "distance_m",
        "mean_speed_kmh",
        "progress_m",
        "turn_at_m",
        "route_m",
        *shown,
        "return",
    ]
    acts = [c for c in ("distinct_actions", "top_share") if c in rows[0]]
    print(" | ".join(cols + acts + (["top_action"] if acts else [])))
    for r in rows:
        top = [f"{r['top_action']} (steer {r['top_steer']:+.2f}, long {r['top_long']:+.1f})"] if acts else []
        print(" | ".join([str(r[c]) for c in cols + acts] + top))
    means = {c: sum(r[c] for r in rows) / len(rows) for c in cols[3:] + acts}
    print("mean | | | " + " | ".join(f"{means[c]:.1f}" for c in cols[3:] + acts))
    if a.csv is not None:
        atomic_write_csv(a.csv, rows, list(rows[0]))
        print(f"wrote {a.csv}", file=sys.stderr)


if __name__ == "__main__":
    main()
