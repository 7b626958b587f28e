"""How far trivial policies get on every town's routes: the figures of docs/routes.md.

    python examples/route_difficulty.py [--towns Town03 CarlaTown03 ...] [--noise] [--ghost]

The real CARLA towns (``CarlaTown01`` ... ``CarlaTown07``, docs/opendrive.md) run the same checks;
a real town uses its built-in namesake's episode list (see
:func:`town_gym.route_difficulty.episode_list`).

A route that a policy holding one action, or picking actions uniformly at random, can complete
measures nothing. Per town, on the episode list the protocol uses for it (held-out towns: the
60-episode evaluation list of ``cli.evaluation.held_out_episodes``; source towns: their 10
episodes of the 20-episode validation list of ``cli.protocol.validation_episodes``), this prints:

- the best constant action (of all 147, each held for the whole episode) and its success;
- a uniformly random policy's success (an action drawn per step, seeded by the episode's seed);
- the privileged route follower's success, collisions/km, lane invasions/100 m, mean distance to
  the path and mean speed;

then one row per route (length, largest heading change, tags, how many constant actions reach the
goal, the follower's result). ``--noise`` adds the start-pose noise (the largest the env accepts:
0.7 m lateral, 0.3 rad heading) to the follower and random runs and drives every constant action
on a sample of noisy list episodes. ``--ghost`` adds the model-free check (``ghost_successes``):
lines, circles and relaxing spirals from the start pose (with ``--noise``, from the corners of the
noise box), driven as fast as physics allows. Everything runs on the privileged ``state``
observation (the fastest; the observation does not change what the car does).

The checks are :mod:`town_gym.route_difficulty`'s; ``tests/town_gym/test_route_difficulty.py``
asserts their bounds.
"""

import argparse
import time

from cli.evaluation import held_out_episodes
from cli.protocol import validation_episodes
from town_gym.route_difficulty import (
    MAX_NOISE,
    GhostDriver,
    best_constant_action,
    best_constant_action_noisy,
    constant_action_outcomes,
    drive,
    episode_list,
    fmt_action,
    follower_policy,
    ghost_successes,
    noise_sample,
    random_policy,
    run_list,
    start_poses,
    state_env,
    success_pct,
    summarise,
)
from town_gym.routes import route_turn_deg
from town_gym.towns import TOWN_NAMES, get_town

VAL_EPISODES = 20  # the paper budget's validation list (val_episodes in cli/hyperparams/*.yaml)


def town_rows(town: str, noise: bool, ghost: bool) -> tuple[str, list[str]]:
    """The town's row of the first table and its rows of the second."""
    env = state_env(town)
    noisy_env = state_env(town, **MAX_NOISE) if noise else env
    routes = get_town(town).routes
    name, specs = episode_list(town, held_out_episodes, validation_episodes(VAL_EPISODES))
    per_route = {r: constant_action_outcomes(env, r) for r in routes}
    if noise:
        best_list = best_constant_action_noisy(noisy_env, noise_sample(specs))
    else:
        best_list = best_constant_action(per_route, [s.route for s in specs])
    best_mean = best_constant_action(per_route, list(routes))
    rnd = run_list(noisy_env, specs, random_policy)
    follow = summarise(run_list(noisy_env, specs, follower_policy))
    ghost_col = ""
    if ghost:
        driver = GhostDriver(town)
        box = (MAX_NOISE["start_lateral_noise"], MAX_NOISE["start_heading_noise"]) if noise else (0.0, 0.0)
        n = sum(len(ghost_successes(driver, route, start_poses(route, *box))) for route in routes.values())
        ghost_col = f" {n} |"
    row = (
        f"| {town} | {name} ({len(specs)}) | {best_list[1]:.1f} | {best_mean[1]:.1f} | "
        f"{fmt_action(best_mean[0]) if best_mean[1] > 0 else '-'} | {success_pct(rnd):.1f} | "
        f"{follow['success_pct']:.1f} | {follow['collisions_per_km']:.2f} | "
        f"{follow['invasions_per_100m']:.2f} | {follow['off_center_m']:.2f} | "
        f"{follow['mean_speed_kmh']:.1f} |{ghost_col}"
    )
    route_rows = []
    for r, route in routes.items():
        fo = drive(env, r, follower_policy())
        route_rows.append(
            f"| {town} | {r} | {route.length:.0f} | {route_turn_deg(route):.0f} | {', '.join(route.tags)} | "
            f"{sum(o.success for o in per_route[r])} | {fo.termination} | {fo.mean_speed_kmh:.1f} | "
            f"{fo.lane_invasions} |"
        )
    return row, route_rows


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--towns", nargs="*", default=list(TOWN_NAMES),
                   help="towns (default: the built-in ones; real towns: CarlaTown01 ... CarlaTown07)")
    p.add_argument("--noise", action="store_true", help="start-pose noise 0.7 m / 0.3 rad (slower)")
    p.add_argument("--ghost", action="store_true", help="also the model-free check (lines, circles, spirals)")
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    rows, route_rows = [], []
    for town in args.towns:
        row, more = town_rows(town, args.noise, args.ghost)
        rows.append(row)
        route_rows += more
    ghost_head = " curves completing a route (model-free) |" if args.ghost else ""
    print("| town | list (episodes) | best constant action, list success % "
          "| best constant action, route mean % | that action | random policy, list success % "
          "| follower success % | follower collisions/km "
          f"| follower invasions/100 m | follower off-centre m | follower speed km/h |{ghost_head}")
    print("|" + " --- |" * (11 + bool(args.ghost)))
    print("\n".join(rows))
    print()
    print("| town | route | length m | turn deg | tags | constant actions reaching the goal | follower "
          "| follower speed km/h | follower invasions |")
    print("|" + " --- |" * 9)
    print("\n".join(route_rows))
    print(f"\n({time.perf_counter() - t0:.0f} s; start noise: {MAX_NOISE if args.noise else 'none'})")


if __name__ == "__main__":
    main()
