"""DreamerV3 speed: gradient updates/s and peak memory per size preset, learn-loop env steps/s.

    .venv/bin/python bench/dreamer_speed.py                    # all figures (CPU: big presets skipped)
    .venv/bin/python bench/dreamer_speed.py --presets debug small --sizes 64
    .venv/bin/python bench/dreamer_speed.py --profile          # torch.profiler table of one debug update
    .venv/bin/python bench/dreamer_speed.py --force            # also run big presets on CPU (slow)
    .venv/bin/python bench/dreamer_speed.py --gpu-paper        # on a GPU: the paper size, fp32 and bf16
    .venv/bin/python bench/dreamer_speed.py --set precision=bfloat16 channels_last=true

``--gpu-paper`` is the one short command for a GPU machine: the ``paper`` preset at 64 x 64 and
128 x 128, 10 timed updates each, once in float32 and once with ``precision=bfloat16`` and
``channels_last=true``. Every row also prints the hours that the paper's budget implies for the
updates alone: 500K env steps at train ratio 512 with 16 x 64 batches are 250,000 updates
(acting, env steps and OpenCLIP come on top).

Each (preset, image size) runs in its own subprocess so that the peak memory (CUDA: max allocated;
CPU: peak RSS of the process) belongs to that configuration alone. Updates use a replay batch of
16 x 64 steps of uint8 RGB frames and the paper's 147 discrete actions; the replay holds random
frames (speed does not depend on content). Figures are printed, never asserted.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np

CPU_SKIP = {"large", "paper"}  # minutes per update on a 2-core CPU; use --force or a GPU
PAPER_UPDATES = 500_000 * 512 // (16 * 64)  # the paper's 500K env steps at train ratio 512


def _hours(s_per_update: float) -> float:
    """Hours of updates alone for the paper's budget."""
    return PAPER_UPDATES * s_per_update / 3600


def _image_env(size: int):
    import gymnasium as gym
    from gymnasium import spaces

    class Frames(gym.Env):
        observation_space = spaces.Box(0, 255, (size, size, 3), np.uint8)
        action_space = spaces.Discrete(147)

        def reset(self, seed=None, options=None):
            super().reset(seed=seed)
            self.t = 0
            return self.observation_space.sample(), {}

        def step(self, action):
            self.t += 1
            return self.observation_space.sample(), 0.0, False, self.t >= 200, {}

    return Frames()


def _fill(model, steps: int) -> None:
    rb = model.replay_buffer
    rng = np.random.default_rng(0)
    n = rb.n_envs
    for i in range(steps):
        step = {
            k: (
                rng.integers(0, 256, (n, *s.shape), dtype=np.uint8)
                if s.dtype == "uint8"
                else np.zeros((n, *s.shape), s.dtype)
            )
            for k, s in rb.fields.items()
        }
        step["is_first"] = np.full(n, i % 500 == 0)
        rb.add(step)


def _peak_mb(device) -> float:
    import torch

    if device.type == "cuda":
        return torch.cuda.max_memory_allocated() / 2**20
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _parse_set(items: list[str]) -> dict:
    """``key=value`` pairs (values as JSON where they parse, else strings) -> overrides."""
    out = {}
    for item in items:
        key, sep, val = item.partition("=")
        if not sep:
            raise SystemExit(f"--set {item!r}: write key=value, e.g. precision=bfloat16")
        try:
            out[key] = json.loads(val)
        except json.JSONDecodeError:
            out[key] = val
    return out


def one(
    preset: str, size: int, updates: int, threads: int, device: str, overrides: dict | None = None
) -> dict:
    import torch

    from dreamer_plugin import DreamerV3

    torch.set_num_threads(threads)
    # the bench's batch (16 x 64) unless --set overrides it
    kwargs = {"batch_size": 16, "batch_length": 64, "replay_capacity": 2000, **(overrides or {})}
    model = DreamerV3("CnnPolicy", _image_env(size), seed=0, size=preset, device=device, **kwargs)
    _fill(model, 300)
    params = sum(p.numel() for p in model.policy.parameters())
    sync = torch.cuda.synchronize if model.device.type == "cuda" else (lambda: None)
    t0 = time.perf_counter()
    model.train_step()  # warm-up (allocations, cuDNN autotune)
    sync()
    warm = time.perf_counter() - t0
    if model.device.type == "cuda":
        torch.cuda.reset_peak_memory_stats()
    r0, c0, t0 = resource.getrusage(resource.RUSAGE_SELF), time.process_time(), time.perf_counter()
    for _ in range(updates):
        model.train_step()
    sync()
    dt = (time.perf_counter() - t0) / max(updates, 1)
    # CPU time of this process per update: on a shared machine it moves far less with the load than
    # the wall clock does (one torch thread: CPU time ~ wall time on an idle core)
    cpu = (time.process_time() - c0) / max(updates, 1)
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    return {
        "preset": preset,
        "size": size,
        "params_M": round(params / 1e6, 2),
        "updates": updates,
        "s_per_update": round(dt, 3),
        "cpu_s_per_update": round(cpu, 3),
        "sys_s_per_update": round((r1.ru_stime - r0.ru_stime) / max(updates, 1), 3),
        "minor_faults_per_update": (r1.ru_minflt - r0.ru_minflt) // max(updates, 1),
        "load_1min": round(os.getloadavg()[0], 2),
        "updates_per_s": round(1 / dt, 3),
        "warmup_s": round(warm, 2),
        "peak_MiB": round(_peak_mb(model.device)),
        "device": str(model.device),
        "threads": threads,
        "hours_paper_budget": round(_hours(dt), 1),
        "overrides": overrides or {},
    }


def learn_loop(threads: int, device: str, steps: int) -> list[dict]:
    import gymnasium as gym
    import torch

    from dreamer_plugin import DreamerV3

    torch.set_num_threads(threads)
    out = []
    for name, make, policy, ratio in [
        ("CartPole-v1", lambda: gym.make("CartPole-v1"), "MlpPolicy", 512.0),
        ("CartPole-v1", lambda: gym.make("CartPole-v1"), "MlpPolicy", 0.0),
        ("frames 64x64", lambda: _image_env(64), "CnnPolicy", 512.0),
    ]:
        n_steps = steps if policy == "MlpPolicy" else max(steps // 5, 20)  # image updates cost seconds on CPU
        model = DreamerV3(
            policy,
            make(),
            seed=0,
            size="debug",
            prefill=100,
            train_ratio=ratio,
                    device=device,
        )
        model.learn(110)  # prefill + first updates outside the timing
        t0 = time.perf_counter()
        n0, u0 = model.num_timesteps, model._n_updates
        model.learn(n_steps, reset_num_timesteps=False)
        dt = time.perf_counter() - t0
        out.append(
            {
                "env": name,
                "train_ratio": ratio,
                "env_steps": model.num_timesteps - n0,
                "updates": model._n_updates - u0,
                "env_steps_per_s": round((model.num_timesteps - n0) / dt, 1),
                "batch": f"{model.cfg.batch_size}x{model.cfg.batch_length}",
            }
        )
    return out


def observe_ab(threads: int, repeats: int = 5) -> dict:
    """Batched RSSM.observe against a per-step obs_step loop (the naive way), same math."""
    import torch

    from dreamer_plugin.nets import sample_onehot
    from dreamer_plugin.rssm import RSSM

    torch.set_num_threads(threads)
    torch.manual_seed(0)
    rssm = RSSM(1024, 147, 128, 128, 16, 16, 0.01)
    B, T = 16, 64
    embed, act = torch.randn(B, T, 1024), torch.zeros(B, T, 147)
    first = torch.zeros(B, T, dtype=torch.bool)
    first[:, 0] = True

    def naive():
        state = rssm.initial(B)
        prev = torch.zeros(B, 147)
        posts, priors = [], []
        for t in range(T):
            post, prior = rssm.obs_step(state, prev, embed[:, t], first[:, t])
            posts.append(post.deter)
            priors.append(prior.logits)
            state, prev = post, act[:, t]
        return torch.stack(posts, 1).sum() + torch.stack(priors, 1).sum()

    def batched():
        post, prior = rssm.observe(embed, act, first)
        return post.deter.sum() + prior.sum()

    res = {}
    for name, fn in [("naive_obs_step_loop", naive), ("batched_observe", batched)]:
        fn().backward()
        t0 = time.perf_counter()
        for _ in range(repeats):
            fn().backward()
        res[name + "_ms"] = round((time.perf_counter() - t0) / repeats * 1000, 1)
    logits = torch.log_softmax(torch.randn(16 * 1024, 16, 16), -1)
    for name, fn in [
        ("multinomial_ms", lambda: torch.multinomial(logits.exp().reshape(-1, 16), 1)),
        ("inverse_cdf_ms", lambda: sample_onehot(logits)),
    ]:
        fn()
        t0 = time.perf_counter()
        for _ in range(repeats):
            fn()
        res[name] = round((time.perf_counter() - t0) / repeats * 1000, 1)
    return res


def profile(threads: int, device: str) -> None:
    import torch

    from dreamer_plugin import DreamerV3

    torch.set_num_threads(threads)
    model = DreamerV3(
        "CnnPolicy",
        _image_env(64),
        seed=0,
        size="debug",
        batch_size=16,
        batch_length=64,
        replay_capacity=2000,
            device=device,
    )
    _fill(model, 300)
    model.train_step()
    with torch.profiler.profile() as prof:
        model.train_step()
    print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=20))


def _table(presets, sizes, updates, threads, device, force, overrides, cuda) -> None:
    """One subprocess per (preset, size); print a row each."""
    note = " ".join(f"{k}={v}" for k, v in overrides.items()) or "float32 (reference)"
    print(f"# options: {note}")
    print(
        f"{'preset':8} {'image':>7} {'params':>8} {'s/update':>9} {'cpu s/upd':>9} {'updates/s':>10} "
        f"{'peak MiB':>9} {'h/paper budget':>14} {'load':>5}"
    )
    for preset in presets:
        for size in sizes:
            if not cuda and preset != "debug" and size >= 128 and not force:
                print(f"{preset:8} {size:>4}x{size:<3} skipped: >8 GiB activations on CPU (GPU or --force)")
                continue
            if not cuda and preset in CPU_SKIP and not force:
                print(
                    f"{preset:8} {size:>4}x{size:<3} skipped: minutes per update on CPU (GPU or --force)"
                )
                continue
            n = updates if preset == "debug" or cuda else 1
            cmd = [sys.executable, __file__, "--one", preset, str(size), str(n)]
            cmd += ["--threads", str(threads), "--device", device]
            cmd += ["--set", *[f"{k}={json.dumps(v)}" for k, v in overrides.items()]] if overrides else []
            res = subprocess.run(cmd, capture_output=True, text=True)
            if res.returncode != 0:
                tail = (res.stderr.strip().splitlines() or ["?"])[-1]
                print(f"{preset:8} {size:>4}x{size:<3} failed: {tail}")
                continue
            r = json.loads(res.stdout.strip().splitlines()[-1])
            print(
                f"{preset:8} {size:>4}x{size:<3} {r['params_M']:>7}M {r['s_per_update']:>9} "
                f"{r['cpu_s_per_update']:>9} {r['updates_per_s']:>10} {r['peak_MiB']:>9} "
                f"{r['hours_paper_budget']:>14} {r['load_1min']:>5}"
            )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--presets", nargs="+", default=["debug", "small", "medium", "large", "paper"])
    p.add_argument("--sizes", nargs="+", type=int, default=[64, 128])
    p.add_argument(
        "--updates", type=int, default=3, help="timed updates (debug preset; 1 for bigger ones on CPU)"
    )
    p.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    p.add_argument("--device", default="auto")
    p.add_argument("--loop-steps", type=int, default=300)
    p.add_argument("--force", action="store_true", help="run large/paper on CPU too")
    p.add_argument("--profile", action="store_true")
    p.add_argument("--skip-loop", action="store_true")
    p.add_argument(
        "--set", nargs="+", default=[], metavar="KEY=VALUE", help="DreamerConfig overrides for the updates"
    )
    p.add_argument(
        "--gpu-paper",
        action="store_true",
        help="paper preset, 64 and 128 px, 10 updates, float32 then bf16 + channels-last (needs CUDA)",
    )
    p.add_argument("--one", nargs=3, metavar=("PRESET", "SIZE", "UPDATES"), help=argparse.SUPPRESS)
    args = p.parse_args()
    overrides = _parse_set(args.set)
    if args.one:
        res = one(args.one[0], int(args.one[1]), int(args.one[2]), args.threads, args.device, overrides)
        print(json.dumps(res))
        return
    if args.profile:
        profile(args.threads, args.device)
        return
    import torch

    cuda = torch.cuda.is_available() and args.device in ("auto", "cuda")
    dev = torch.cuda.get_device_name() if cuda else f"CPU, {args.threads} thread(s)"
    print(f"# DreamerV3 update speed, batch 16 x 64, 147 discrete actions, device: {dev}")
    print(
        "# h/paper budget: hours of updates alone for 500K env steps at train ratio 512 "
        f"({PAPER_UPDATES:,} updates)"
    )
    if args.gpu_paper:
        if not cuda:
            raise SystemExit("--gpu-paper needs a CUDA device (torch.cuda.is_available() is False)")
        for opts in ({}, {"precision": "bfloat16", "channels_last": True}):
            _table(["paper"], [64, 128], 10, args.threads, args.device, True, {**opts, **overrides}, cuda)
        return
    _table(args.presets, args.sizes, args.updates, args.threads, args.device, args.force, overrides, cuda)
    print("\n# RSSM observe (B 16 x T 64, forward + backward) and latent sampling (16k x 16 x 16)")
    print(json.dumps(observe_ab(args.threads)))
    if not args.skip_loop:
        print("\n# learn loop at the debug size (acting + replay + updates)")
        for r in learn_loop(args.threads, args.device, args.loop_steps):
            print(json.dumps(r))


if __name__ == "__main__":
    main()
