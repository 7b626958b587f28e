"""Side-by-side time of one full DreamerV3 update: this learner against NM512/dreamerv3-torch.

    .venv/bin/python bench/peer_speed.py --peer-dir ~/src/dreamerv3-torch
    .venv/bin/python bench/peer_speed.py --presets debug small --alternations 3 --threads 1
    .venv/bin/python bench/peer_speed.py --params-only          # parameter counts, part by part
    .venv/bin/python bench/peer_speed.py --peer-malloc          # also the peer with our allocator setting
    .venv/bin/python bench/peer_speed.py --profile --updates 2 1  # world model / behaviour split, top ops

The peer is not part of this repository (nor installed by it): get it with
``git clone https://github.com/NM512/dreamerv3-torch`` and pass the directory with ``--peer-dir``
or the environment variable ``DREAMER_PEER_DIR``. Only its ``models.py``, ``networks.py`` and
``tools.py`` are imported (``tools.py`` pulls in ``torch.utils.tensorboard``); nothing of the
peer is copied here.

Version: :func:`peer_config` is the peer's mid-2023 flat configuration (``actor_layers``,
``dyn_input_layers``, ``dyn_cell``, ...), as ``models.py`` b576ede and ``networks.py`` 0faa10f
take it. The checkout measured in docs/benchmarks.md was rebuilt from those two files and
``tools.py`` 7433d1e. It needed two bridges: ``WorldModel`` passes ``batch_size`` and
``batch_length`` to an ``RSSM`` that does not take them, and ``tools.schedule`` is a float
constant. Later upstream versions nest the actor, critic and head settings (``config.actor["layers"]``)
and change the ``RSSM`` arguments; for those, ``peer_config`` needs the same sizes in the new keys.

For each size preset of ours (``debug``, ``small``), the peer's ``WorldModel`` and
``ImagBehavior`` are built with the matching sizes (deter, hidden, stoch x classes, units, head
layers, CNN depth, minres 4, LayerNorm GRU, one input and one output layer in the RSSM) and our
defaults for the rest (Adam learning rates, epsilons and clips, KL scales and free bits, discount
0.997, lambda 0.95, imagination horizon 15 from all 16 x 64 posterior states, 147 discrete
actions, REINFORCE actor gradient as ours uses for discrete actions, return normalisation, slow
critic). Both learn from the same kind of synthetic batch: 16 sequences x 64 steps of random
uint8 64 x 64 x 3 frames and one-hot random actions. Our update is ``DreamerV3.train_step`` (replay
sampling included), timed by ``bench/dreamer_speed.py``'s ``one``; the peer's is what its
``Dreamer._train`` runs: ``WorldModel._train(batch)`` then ``ImagBehavior._train(post, reward)``,
on a batch stacked from 16 sequences as its dataset generator does, eager (no ``torch.compile``),
float32.

Each measurement runs in its own subprocess with one torch thread (``--threads``); ours and the
peer's alternate (the order flips every round), and each prints wall and CPU seconds per update
and the load averages. The summary gives medians and the ratio ours / peer per size. Figures are
printed, never asserted.

Known differences besides the code: our imagined trajectory has H + 1 = 16 states (start plus 15
predicted) for the heads, the peer's 15 (its 15th prediction is computed but dropped); the peer
draws categorical samples with ``torch.distributions`` (``multinomial``), ours by inverse CDF.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

HERE = Path(__file__).resolve().parent
PEER_ENV = "DREAMER_PEER_DIR"
CLONE_HINT = "git clone https://github.com/NM512/dreamerv3-torch"
N_ACTIONS, IMAGE, BATCH, LENGTH = 147, 64, 16, 64


def peer_dir(arg: str | None) -> Path:
    """The peer checkout from ``--peer-dir`` or ``$DREAMER_PEER_DIR``; exits with a hint if absent."""
    path = arg or os.environ.get(PEER_ENV)
    if not path or not (Path(path) / "models.py").is_file():
        where = f"{path!r} has no models.py" if path else f"no --peer-dir and ${PEER_ENV} is unset"
        raise SystemExit(f"peer_speed: NM512/dreamerv3-torch not found ({where}); get it with: {CLONE_HINT}")
    return Path(path).resolve()


def peer_config(preset: str) -> SimpleNamespace:
    """The peer's flat config with the sizes of our ``preset`` and our defaults for the rest."""
    from dreamer_plugin.config import make_config

    c = make_config(preset)
    cnn = dict(
        mlp_keys="$^", cnn_keys="image", act="SiLU", norm="LayerNorm", cnn_depth=c.cnn_depth, kernel_size=4,
        minres=c.cnn_minres, mlp_layers=c.mlp_layers, mlp_units=c.units,
    )
    return SimpleNamespace(
        device="cpu", precision=32, num_actions=N_ACTIONS, batch_size=BATCH, batch_length=LENGTH,
        # world model
        encoder={**cnn, "symlog_inputs": True},
        decoder={**cnn, "cnn_sigmoid": False, "image_dist": "mse", "vector_dist": "symlog_mse"},
        dyn_stoch=c.stoch, dyn_discrete=c.classes, dyn_deter=c.deter, dyn_hidden=c.hidden,
        dyn_input_layers=1, dyn_output_layers=1, dyn_rec_depth=1, dyn_shared=False, dyn_temp_post=True,
        dyn_cell="gru_layer_norm", dyn_mean_act="none", dyn_std_act="sigmoid2", dyn_min_std=0.1,
        unimix_ratio=c.unimix, initial="learned", act="SiLU", norm="LayerNorm", units=c.units,
        reward_head="symlog_disc", reward_layers=c.head_layers, cont_layers=c.head_layers,
        grad_heads=["decoder", "reward", "cont"], reward_scale=c.reward_loss_scale, cont_scale=c.cont_scale,
        kl_free=c.free_bits, dyn_scale=c.dyn_scale, rep_scale=c.rep_scale,
        model_lr=c.model_lr, opt_eps=c.model_eps, grad_clip=c.model_clip, weight_decay=0.0, opt="adam",
        # behaviour
        actor_layers=c.head_layers, actor_dist="onehot", actor_init_std=1.0, actor_min_std=c.actor_min_std,
        actor_max_std=c.actor_max_std, actor_temp=0.1, action_unimix_ratio=c.unimix,
        value_head="symlog_disc", value_layers=c.head_layers, slow_value_target=True,
        slow_target_update=c.slow_critic_every, slow_target_fraction=c.slow_critic_fraction,
        actor_lr=c.actor_lr, value_lr=c.critic_lr, ac_opt_eps=c.actor_eps, actor_grad_clip=c.actor_clip,
        value_grad_clip=c.critic_clip, reward_EMA=True, imag_horizon=c.imag_horizon, imag_sample=True,
        imag_gradient=c.actor_grad_discrete, discount=c.discount, discount_lambda=c.return_lambda,
        future_entropy=False, value_decay=0.0, behavior_stop_grad=True,
        # Dreamer.__init__ turns these into schedules (callables); constants here
        actor_entropy=lambda: c.actor_entropy, actor_state_entropy=lambda: 0.0, imag_gradient_mix=lambda: 0.0,
    )


def build_peer(preset: str, path: Path):
    """The peer's world model and behaviour for ``preset`` (gradients off, as its main() leaves them)."""
    from gymnasium import spaces

    sys.path.insert(0, str(path))
    import models  # the peer's

    cfg = peer_config(preset)
    obs_space = spaces.Dict(
        {
            "image": spaces.Box(0, 255, (IMAGE, IMAGE, 3), np.uint8),
            "is_first": spaces.Box(0, 1, (1,), bool),
            "is_terminal": spaces.Box(0, 1, (1,), bool),
        }
    )
    wm = models.WorldModel(obs_space, spaces.Discrete(N_ACTIONS), 0, cfg)
    behavior = models.ImagBehavior(cfg, wm, cfg.behavior_stop_grad)
    wm.requires_grad_(False)
    behavior.requires_grad_(False)
    return wm, behavior


def peer_sequences(seed: int = 0) -> list[dict[str, np.ndarray]]:
    """16 random sequences of 64 steps in the peer's episode format."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(BATCH):
        is_first = np.zeros(LENGTH, bool)
        is_first[0] = True  # the peer's sampler marks the first step of every sampled chunk
        out.append(
            {
                "image": rng.integers(0, 256, (LENGTH, IMAGE, IMAGE, 3), dtype=np.uint8),
                "action": np.eye(N_ACTIONS, dtype=np.float32)[rng.integers(0, N_ACTIONS, LENGTH)],
                "reward": np.zeros(LENGTH, np.float32),
                "discount": np.ones(LENGTH, np.float32),
                "is_first": is_first,
                "is_terminal": np.zeros(LENGTH, bool),
            }
        )
    return out


def peer_update(wm, behavior, seqs: list[dict[str, np.ndarray]]) -> tuple[float, float]:
    """One update as the peer's ``Dreamer._train`` runs it (after its dataset stacks a batch).

    Returns the wall seconds of the world-model part (batch stacking included) and of the
    behaviour part.
    """
    t0 = time.perf_counter()
    data = {k: np.stack([s[k] for s in seqs], 0) for k in seqs[0]}
    post, _context, _mets = wm._train(data)
    t1 = time.perf_counter()
    reward = lambda f, s, a: wm.heads["reward"](wm.dynamics.get_feat(s)).mode()  # noqa: E731
    behavior._train(post, reward)
    return t1 - t0, time.perf_counter() - t1


def run_peer(preset: str, updates: int, threads: int, path: Path, malloc: bool = False) -> dict:
    """Time ``updates`` peer updates after one warm-up, in this process.

    ``malloc``: first apply our allocator setting (:func:`dreamer_plugin.agent.tune_malloc`, which
    our learner applies to its own process) to this process too.
    """
    import torch

    if malloc:
        from dreamer_plugin.agent import tune_malloc

        tune_malloc()
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    wm, behavior = build_peer(preset, path)
    seqs = peer_sequences()
    t0 = time.perf_counter()
    peer_update(wm, behavior, seqs)
    warm = time.perf_counter() - t0
    r0, c0, t0 = resource.getrusage(resource.RUSAGE_SELF), time.process_time(), time.perf_counter()
    for _ in range(updates):
        peer_update(wm, behavior, seqs)
    dt = (time.perf_counter() - t0) / updates
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    return {
        "learner": "peer+malloc" if malloc else "peer",
        "preset": preset,
        "updates": updates,
        "s_per_update": round(dt, 3),
        "cpu_s_per_update": round((time.process_time() - c0) / updates, 3),
        "sys_s_per_update": round((r1.ru_stime - r0.ru_stime) / updates, 3),
        "warmup_s": round(warm, 2),
        "peak_MiB": round(r1.ru_maxrss / 1024),
        "load": [round(x, 2) for x in os.getloadavg()],
    }


def run_ours(preset: str, updates: int, threads: int) -> dict:
    """Time ``updates`` of our updates after one warm-up, as ``bench/dreamer_speed.py`` does."""
    sys.path.insert(0, str(HERE))
    import dreamer_speed

    r = dreamer_speed.one(preset, IMAGE, updates, threads, "cpu")
    keys = ("preset", "updates", "s_per_update", "cpu_s_per_update", "sys_s_per_update", "warmup_s")
    keys += ("peak_MiB",)
    return {"learner": "ours", **{k: r[k] for k in keys}, "load": [round(x, 2) for x in os.getloadavg()]}


def _build_ours(preset: str):
    """Our learner with a replay of random frames, as ``bench/dreamer_speed.py`` builds it."""
    from dreamer_speed import _fill, _image_env

    from dreamer_plugin import DreamerV3

    model = DreamerV3(
        "CnnPolicy", _image_env(IMAGE), seed=0, size=preset, batch_size=BATCH, batch_length=LENGTH,
        replay_capacity=2000, device="cpu",
    )
    _fill(model, 300)
    return model


def profile_one(learner: str, preset: str, updates: int, threads: int, path: Path) -> dict:
    """Phase split (world model / behaviour) of ``updates`` updates, then a profile of one more."""
    import torch

    sys.path.insert(0, str(HERE))
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    if learner == "ours":
        model = _build_ours(preset)
        ac, marks = model.policy.ac, []
        loss = ac.loss

        def timed_loss(*a, **k):  # the behaviour part of train_step starts with ac.loss
            marks.append(time.perf_counter())
            return loss(*a, **k)

        ac.loss = timed_loss

        def update() -> tuple[float, float]:
            t0 = time.perf_counter()
            model.train_step()
            return marks[-1] - t0, time.perf_counter() - marks[-1]
    else:
        wm, behavior = build_peer(preset, path)
        seqs = peer_sequences()

        def update() -> tuple[float, float]:
            return peer_update(wm, behavior, seqs)

    update()  # warm-up
    split = [update() for _ in range(updates)]
    with torch.profiler.profile(record_shapes=True) as prof:
        update()
    ops = sorted(prof.key_averages(), key=lambda e: -e.self_cpu_time_total)
    convs = [e for e in prof.key_averages(group_by_input_shape=True) if "convolution" in e.key]
    return {
        "learner": learner,
        "preset": preset,
        "world_model_s": round(statistics.mean(a for a, _ in split), 3),
        "behaviour_s": round(statistics.mean(b for _, b in split), 3),
        "load": [round(x, 2) for x in os.getloadavg()],
        "self_cpu_total_ms": round(sum(e.self_cpu_time_total for e in ops) / 1e3),
        "ops": {e.key: [round(e.self_cpu_time_total / 1e3, 1), e.count] for e in ops[:80]},
        "convs": {f"{e.key} {e.input_shapes[:2]}": round(e.self_cpu_time_total / 1e3, 1) for e in convs},
    }


def print_profiles(ours: dict, peer: dict, rows: int = 15) -> None:
    """Phase split side by side, the biggest ops of ours, the ops where ours spends more, convolutions."""
    for r in (ours, peer):
        load = " ".join(f"{x:.2f}" for x in r["load"])
        print(
            f"  {r['learner']:4} world model {r['world_model_s']:.3f} s  behaviour {r['behaviour_s']:.3f} s"
            f"  profiled self CPU {r['self_cpu_total_ms']} ms  load {load}"
        )
    names = set(ours["ops"]) | set(peer["ops"])
    get = lambda r, n: r["ops"].get(n, [0.0, 0])  # noqa: E731
    diff = {n: get(ours, n)[0] - get(peer, n)[0] for n in names}
    head = f"{'ours':>9} {'calls':>6} {'peer':>9} {'calls':>6}"
    biggest = sorted(names, key=lambda n: -get(ours, n)[0])[:rows]
    more = [n for n in sorted(names, key=lambda n: -diff[n]) if diff[n] > 0][:rows]
    for title, sel in (("biggest in ours", biggest), ("ours spends more than the peer", more)):
        print(f"  {title + ' (self CPU ms, one update)':48} {head}")
        for n in sel:
            a, b = get(ours, n), get(peer, n)
            print(f"    {n[:46]:46} {a[0]:>9.1f} {a[1]:>6} {b[0]:>9.1f} {b[1]:>6}")
    print(f"  {'convolutions by input shapes (self CPU ms)':48} {'ours':>9} {'peer':>9}")
    for r in (ours, peer):
        for k, v in sorted(r["convs"].items(), key=lambda kv: -kv[1])[:8]:
            print(f"    {r['learner']:4} {k[:90]:90} {v:>8.1f}")


def _count(module) -> int:
    return sum(p.numel() for p in module.parameters())


def param_table(preset: str, path: Path) -> list[tuple[str, int, int]]:
    """(part, ours, peer) parameter counts for ``preset``."""
    from dreamer_speed import _image_env

    from dreamer_plugin import DreamerV3

    ours = DreamerV3("CnnPolicy", _image_env(IMAGE), seed=0, size=preset, replay_capacity=2000, device="cpu")
    wm, ac = ours.policy.wm, ours.policy.ac
    pwm, pb = build_peer(preset, path)
    rows = [
        ("CNN encoder", _count(wm.cnn), _count(pwm.encoder)),
        ("RSSM", _count(wm.rssm), _count(pwm.dynamics)),
        ("CNN decoder", _count(wm.cnn_dec), _count(pwm.heads["decoder"])),
        ("reward head", _count(wm.reward_head), _count(pwm.heads["reward"])),
        ("continue head", _count(wm.cont_head), _count(pwm.heads["cont"])),
        ("actor", _count(ac.actor), _count(pb.actor)),
        ("critic", _count(ac.critic), _count(pb.value)),
        ("slow critic", _count(ac.slow_critic), _count(pb._slow_value)),
    ]
    peer_total = _count(pwm) + _count(pb.actor) + _count(pb.value) + _count(pb._slow_value)
    rows.append(("total", _count(ours.policy), peer_total))
    return rows


def _child(cmd: list[str]) -> dict | None:
    res = subprocess.run([sys.executable, __file__, *cmd], capture_output=True, text=True)
    if res.returncode != 0:
        print(f"  failed: {(res.stderr.strip().splitlines() or ['?'])[-1]}")
        return None
    return json.loads(res.stdout.strip().splitlines()[-1])


def _row(r: dict) -> str:
    load = " ".join(f"{x:.2f}" for x in r["load"])
    return (
        f"  {r['learner']:11} {r['preset']:6} {r['s_per_update']:>8.3f} s/update"
        f"  cpu {r['cpu_s_per_update']:>8.3f} s"
        f"  (sys {r['sys_s_per_update']:.3f})  warm-up {r['warmup_s']:>6.2f} s  peak {r['peak_MiB']:>5} MiB"
        f"  load {load}"
    )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--peer-dir", help=f"NM512/dreamerv3-torch checkout (default ${PEER_ENV})")
    p.add_argument("--presets", nargs="+", default=["debug", "small"])
    p.add_argument("--alternations", type=int, default=3, help="rounds of (ours, peer) per preset")
    p.add_argument("--updates", type=int, nargs="+", default=[3, 1], help="timed updates per run, per preset")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument(
        "--peer-malloc",
        action="store_true",
        help="also time the peer with our glibc allocator setting (tune_malloc) applied to its process",
    )
    p.add_argument("--params-only", action="store_true")
    p.add_argument(
        "--profile",
        action="store_true",
        help="per preset: world-model / behaviour split and torch.profiler ops, ours against the peer",
    )
    hidden = dict(nargs=3, metavar=("LEARNER", "PRESET", "UPDATES"), help=argparse.SUPPRESS)
    p.add_argument("--profile-child", **hidden)
    p.add_argument("--child", **hidden)
    args = p.parse_args()
    path = peer_dir(args.peer_dir)
    if args.profile_child:
        learner, preset, n = args.profile_child[0], args.profile_child[1], int(args.profile_child[2])
        print(json.dumps(profile_one(learner, preset, n, args.threads, path)))
        return
    if args.profile:
        for i, preset in enumerate(args.presets):
            n = args.updates[min(i, len(args.updates) - 1)]
            print(f"\n## {preset}: world model / behaviour s per update (mean of {n}), one profiled update")
            cmd = ["--profile-child", "{}", preset, str(n), "--threads", str(args.threads)]
            cmd += ["--peer-dir", str(path)]
            res = [_child([c.format(who) for c in cmd]) for who in ("ours", "peer")]
            if None not in res:
                print_profiles(*res)
        return
    if args.child:
        learner, preset, n = args.child[0], args.child[1], int(args.child[2])
        if learner == "ours":
            res = run_ours(preset, n, args.threads)
        else:
            res = run_peer(preset, n, args.threads, path, malloc=learner == "peer+malloc")
        print(json.dumps(res))
        return
    print(f"# one update, batch {BATCH} x {LENGTH}, {IMAGE}x{IMAGE}x3 uint8, {N_ACTIONS} discrete actions, "
          f"horizon 15, CPU, {args.threads} torch thread(s); peer: {path}")
    for preset in args.presets:
        sys.path.insert(0, str(HERE))
        print(f"\n## {preset}: parameters (ours / peer)")
        for part, a, b in param_table(preset, path):
            print(f"  {part:14} {a:>11,} {b:>11,}  {'same' if a == b else f'differs by {a - b:+,}'}")
    if args.params_only:
        return
    summary = []
    for i, preset in enumerate(args.presets):
        n = args.updates[min(i, len(args.updates) - 1)]
        print(f"\n## {preset}: {args.alternations} alternations, 1 warm-up + {n} timed update(s) per run")
        learners = ["ours", "peer"] + (["peer+malloc"] if args.peer_malloc else [])
        runs: dict[str, list[dict]] = {name: [] for name in learners}
        for k in range(args.alternations):
            for learner in learners if k % 2 == 0 else learners[::-1]:
                cmd = ["--child", learner, preset, str(n), "--threads", str(args.threads)]
                r = _child([*cmd, "--peer-dir", str(path)])
                if r is not None:
                    runs[learner].append(r)
                    print(_row(r), flush=True)
        if runs["ours"] and runs["peer"]:
            med = {k: statistics.median(r["s_per_update"] for r in v) for k, v in runs.items() if v}
            cpu = {k: statistics.median(r["cpu_s_per_update"] for r in v) for k, v in runs.items() if v}
            # round k ran ours and the peer back to back: their ratio is the least drift-prone figure
            rounds = zip(runs["ours"], runs["peer"], strict=False)
            pairs = [a["s_per_update"] / b["s_per_update"] for a, b in rounds]
            summary.append((preset, med, cpu, pairs))
    print("\n## summary (medians over the runs; ratio = ours / peer)")
    for preset, med, cpu, pairs in summary:
        print(
            f"  {preset:6} ours {med['ours']:.3f} s  peer {med['peer']:.3f} s"
            f"  ratio {med['ours'] / med['peer']:.3f}"
            f"  | CPU s: ours {cpu['ours']:.3f}  peer {cpu['peer']:.3f}"
            f"  ratio {cpu['ours'] / cpu['peer']:.3f}"
            f"  | per-round ratios {', '.join(f'{x:.3f}' for x in pairs)}"
        )
        if "peer+malloc" in med:
            print(
                f"  {'':6} peer+malloc {med['peer+malloc']:.3f} s (CPU {cpu['peer+malloc']:.3f} s): "
                f"ratio ours / peer+malloc {med['ours'] / med['peer+malloc']:.3f}"
                f" (CPU {cpu['ours'] / cpu['peer+malloc']:.3f})"
            )
    print(f"  load averages now: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
