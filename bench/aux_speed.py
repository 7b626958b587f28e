"""Cost of the paper's auxiliaries: OpenCLIP embeddings/s and the per-update slowdown of sem_adv_aux.

    .venv/bin/python bench/aux_speed.py                    # all of it, all CPU cores
    .venv/bin/python bench/aux_speed.py --threads 1 --updates 5
    .venv/bin/python bench/aux_speed.py --skip-updates     # OpenCLIP only
    .venv/bin/python bench/aux_speed.py --threads 1 --skip-updates --state   # + the state-only check
    .venv/bin/python bench/aux_speed.py --threads 1 --skip-updates --pipeline  # + clip_pipeline

1. OpenCLIP ViT-B-32 image embeddings per second on CPU, batched (batch sizes 1, 16, 64), for
   128 x 128 uint8 frames through the full target path (PIL conversion, the evaluation
   preprocessing up to 224 x 224, the image tower, L2 normalisation, float16). The model is the
   randomly initialised ViT-B-32 (no weights can be downloaded here); the pretrained
   ``laion2b_s34b_b79k`` model has the same architecture and the same cost.
2. Milliseconds per gradient update (world model + actor + critic) of ``dreamer_std`` and
   ``sem_adv_aux`` at the learner's ``debug`` size (replay batch 16 x 64) on 128 x 128 frames,
   and the ratio; the two agents' updates alternate, so a change in machine load hits both.
   Replay is filled from a synthetic 128 x 128 env that reports town labels and
   cycles through a few distinct frames, so the OpenCLIP targets are computed once per distinct
   frame (the update cost does not depend on their values).
3. The OpenCLIP cost per environment step (one frame per step, embedded in batches of 64) next to
   the update cost per environment step at the paper's train ratio (512 replayed steps per env
   step, i.e. 0.5 updates per env step at batch 16 x 64).

4. With ``--state``: the CPU driving check (``cpu_state`` preset, docs/dreamer.md) on Town05,
   ``dreamer_std`` on ``observation="state"`` against ``sem_adv_aux`` on ``observation="dict"``
   with ``encoder_keys = decoder_keys = "state"`` (the world model on the state vector, the
   camera frame kept in replay for OpenCLIP): milliseconds per env step of the two envs, per
   gradient update at the debug size (replay batch 16 x 32), alternating, and the cost per env
   step at the preset's train ratio 64 (0.125 updates per env step) with the OpenCLIP frame.

5. With ``--pipeline``: the same state-only ``sem_adv_aux`` agent at the ``cpu_state`` train ratio,
   timed end to end through ``learn`` (acting, storing, OpenCLIP targets, updates) after an
   untimed prefill, with ``clip_pipeline`` off and on in alternating rounds: wall and CPU
   milliseconds per env step. The pipeline runs OpenCLIP in a second thread, so its gain needs a
   second free core; on a busy machine it shows the contention instead.

Figures are printed, never asserted. Timings on a shared machine are noisy.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
import yaml
from gymnasium import spaces

from dreamer_plugin.auxiliary.clip_targets import OpenClipEmbedder


class SyntheticTownEnv(gym.Env):
    """128 x 128 RGB frames (a few distinct ones), Discrete(147), town_gym's town infos."""

    def __init__(self, size: int = 128, distinct: int = 16):
        rng = np.random.default_rng(0)
        self.frames = rng.integers(0, 256, (2, distinct, size, size, 3), dtype=np.uint8)
        self.observation_space = spaces.Box(0, 255, (size, size, 3), np.uint8)
        self.action_space = spaces.Discrete(147)

    def _info(self):
        return {"town": ("Town05", "Town06")[self.k], "domain_label": self.k}

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.k, self.t = int(self.np_random.integers(2)), 0
        return self.frames[self.k, 0], self._info()

    def step(self, action):
        self.t += 1
        done = self.t >= 200
        return self.frames[self.k, self.t % self.frames.shape[1]], 0.0, done, False, self._info()


def clip_rate(threads: int, seconds: float) -> dict[int, float]:
    torch.set_num_threads(threads)
    embedder = OpenClipEmbedder(pretrained=None, batch_size=64)
    frames = np.random.default_rng(0).integers(0, 256, (64, 128, 128, 3), dtype=np.uint8)
    rates = {}
    for batch in (1, 16, 64):
        embedder.batch_size = batch
        embedder.embed(frames[:batch])                       # warm-up
        done, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds or done < batch:
            embedder.embed(frames[:batch])
            done += batch
        rates[batch] = done / (time.perf_counter() - start)
    return rates


class OncePerFrame(OpenClipEmbedder):
    """The OpenCLIP embedder, run once per distinct frame (replay filling only)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.memo: dict[bytes, np.ndarray] = {}

    def embed(self, frames):
        frames = np.asarray(frames)
        keys = [f.tobytes() for f in frames]
        new = [i for i, key in enumerate(keys) if key not in self.memo]
        if new:
            for i, row in zip(new, super().embed(frames[new]), strict=True):
                self.memo[keys[i]] = row
        return np.stack([self.memo[key] for key in keys])


def update_ms(names: tuple[str, ...], threads: int, updates: int) -> dict[str, list[float]]:
    """Milliseconds per ``train_step`` of each variant, timed in alternation (same machine load)."""
    from dreamer_plugin.variants import VARIANT_CLASSES

    torch.set_num_threads(threads)
    models = {}
    for name in names:
        model = VARIANT_CLASSES[name]("CnnPolicy", SyntheticTownEnv(), seed=0, size="debug", prefill=10**9,
                                      clip_pretrained=None)
        if model.auxiliaries is not None and model.auxiliaries.clip_key is not None:
            model.auxiliaries.set_embedder(OncePerFrame(pretrained=None, batch_size=64))
        model.learn(model.cfg.batch_length * 4)              # fill replay, no update (prefill)
        model.train_step()                                   # warm-up
        models[name] = model
    times: dict[str, list[float]] = {name: [] for name in names}
    for _ in range(updates):
        for name, model in models.items():
            start = time.perf_counter()
            model.train_step()
            times[name].append(1000.0 * (time.perf_counter() - start))
    return times


#: The ``cpu_state`` budget's train ratio (cli/hyperparams/dreamer.yaml), read from there.
STATE_TRAIN_RATIO = yaml.safe_load(
    (Path(__file__).resolve().parents[1] / "cli" / "hyperparams" / "dreamer.yaml").read_text()
)["budgets"]["cpu_state"]["algo"]["train_ratio"]


def state_check_ms(
    threads: int, updates: int, env_steps: int
) -> tuple[dict[str, float], dict[str, list[float]]]:
    """Env step and update milliseconds of the state-only driving check (section 4), alternating."""
    import town_gym  # noqa: F401  (registers the ids)
    from dreamer_plugin.variants import VARIANT_CLASSES

    torch.set_num_threads(threads)
    runs = {
        "dreamer_std": ("MlpPolicy", "state", {}),
        "sem_adv_aux": ("MultiInputPolicy", "dict", dict(encoder_keys="state", decoder_keys="state")),
    }
    models, step_ms = {}, {}
    for name, (policy, observation, keys) in runs.items():
        env = gym.make("TownGym/Town05-v0", observation=observation)
        env.reset(seed=0)
        start = time.perf_counter()
        for _ in range(env_steps):
            if any(env.step(env.action_space.sample())[2:4]):
                env.reset()
        step_ms[name] = 1000.0 * (time.perf_counter() - start) / env_steps
        model = VARIANT_CLASSES[name](policy, env, seed=0, size="debug", prefill=10**9, clip_pretrained=None,
                                      **keys)
        model.learn(model.cfg.batch_length * 3)              # fill replay (real OpenCLIP targets), no update
        model.train_step()                                   # warm-up
        models[name] = model
    times: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(updates):
        for name, model in models.items():
            start = time.perf_counter()
            model.train_step()
            times[name].append(1000.0 * (time.perf_counter() - start))
    for name, model in models.items():
        start = time.perf_counter()
        for _ in range(10):
            model.replay_buffer.sample(model.cfg.batch_size, model.cfg.batch_length)
        print(f"{name}: replay batch sampling {100.0 * (time.perf_counter() - start):.1f} ms of each update")
    wm = models["sem_adv_aux"].policy.wm
    print(f"sem_adv_aux world model: encoder keys {wm.layout.keys}, decoder keys {wm.dec_layout.keys}, "
          f"CNN {wm.cnn is not None}; replay fields {sorted(models['sem_adv_aux'].replay_buffer.fields)}")
    return step_ms, times


def pipeline_ms(threads: int, steps: int, rounds: int) -> dict[bool, list[tuple[float, float]]]:
    """(wall, CPU) ms per env step of ``learn`` with ``clip_pipeline`` off and on, alternating (section 5)."""
    import town_gym  # noqa: F401  (registers the ids)
    from dreamer_plugin.variants import SemAdvAux

    torch.set_num_threads(threads)
    models = {}
    for piped in (False, True):
        env = gym.make("TownGym/Town05-v0", observation="dict")
        model = SemAdvAux("MultiInputPolicy", env, seed=0, size="debug", clip_pretrained=None,
                          encoder_keys="state", decoder_keys="state", train_ratio=STATE_TRAIN_RATIO,
                          prefill=256, clip_pipeline=piped)
        model.learn(256)                                     # prefill (random actions), untimed
        models[piped] = model
    times: dict[bool, list[tuple[float, float]]] = {False: [], True: []}
    for _ in range(rounds):
        for piped, model in models.items():
            wall, cpu = time.perf_counter(), time.process_time()
            model.learn(steps, reset_num_timesteps=False)
            times[piped].append((1000.0 * (time.perf_counter() - wall) / steps,
                                 1000.0 * (time.process_time() - cpu) / steps))
    return times


def pipeline_check(args: argparse.Namespace) -> None:
    """Print section 5."""
    print(f"\nsem_adv_aux state-only learn() on Town05, train ratio {STATE_TRAIN_RATIO}, "
          f"{args.pipeline_steps} env steps a round, clip_pipeline off / on alternating")
    times = pipeline_ms(args.threads, args.pipeline_steps, args.rounds)
    print("| clip_pipeline | wall ms/env step (rounds) | CPU ms/env step (rounds) |")
    print("| --- | --- | --- |")
    for piped, values in times.items():
        walls = ", ".join(f"{w:.0f}" for w, _ in values)
        cpus = ", ".join(f"{c:.0f}" for _, c in values)
        print(f"| {piped} | {walls} | {cpus} |")
    ratios = [on[0] / off[0] for off, on in zip(times[False], times[True], strict=True)]
    print(f"wall time on / off: {', '.join(f'{r:.2f}x' for r in ratios)}; "
          f"load average {', '.join(f'{x:.2f}' for x in os.getloadavg())}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1, help="torch CPU threads")
    parser.add_argument("--seconds", type=float, default=8.0, help="time per OpenCLIP batch size")
    parser.add_argument("--updates", type=int, default=8, help="timed updates per variant")
    parser.add_argument("--skip-updates", action="store_true")
    parser.add_argument("--state", action="store_true", help="also time the state-only driving check")
    parser.add_argument("--env-steps", type=int, default=200, help="timed env steps per observation type")
    parser.add_argument("--pipeline", action="store_true", help="also time learn() with clip_pipeline off/on")
    parser.add_argument("--pipeline-steps", type=int, default=512, help="timed env steps per pipeline round")
    parser.add_argument("--rounds", type=int, default=2, help="alternating rounds of the pipeline timing")
    args = parser.parse_args()
    print(f"torch {torch.__version__}, {args.threads} CPU thread(s), {os.cpu_count()} core(s) here")
    rates = clip_rate(args.threads, args.seconds)
    print("\nOpenCLIP ViT-B-32, 128x128 uint8 frames -> 512-d float16 unit-norm targets (CPU)")
    print("| batch | embeddings/s | ms/frame |")
    print("| --- | --- | --- |")
    for batch, rate in rates.items():
        print(f"| {batch} | {rate:.1f} | {1000.0 / rate:.1f} |")
    if args.state:
        state_check(args, 1000.0 / rates[64])
    if args.pipeline:
        pipeline_check(args)
    if args.skip_updates:
        return
    print("\nGradient update at the debug size (batch 16 x 64, 128x128 frames)")
    print("| variant | median ms/update | min ms/update |")
    print("| --- | --- | --- |")
    times = update_ms(("dreamer_std", "sem_adv_aux"), args.threads, args.updates)
    for name, values in times.items():
        print(f"| {name} | {statistics.median(values):.0f} | {min(values):.0f} |")
    std, ours = statistics.median(times["dreamer_std"]), statistics.median(times["sem_adv_aux"])
    pairs = [b / a for a, b in zip(times["dreamer_std"], times["sem_adv_aux"], strict=True)]
    by_min = min(times["sem_adv_aux"]) / min(times["dreamer_std"])
    print(f"\nsem_adv_aux / dreamer_std per update: {ours / std:.2f}x by medians, "
          f"{statistics.median(pairs):.2f}x median of back-to-back pairs, {by_min:.2f}x by minima")
    clip_ms = 1000.0 / rates[64]
    per_step_std, per_step_ours = 0.5 * std, 0.5 * ours + clip_ms
    print(f"per env step at train ratio 512 (0.5 updates/step): dreamer_std {per_step_std:.0f} ms, "
          f"sem_adv_aux {per_step_ours:.0f} ms ({0.5 * ours:.0f} update + {clip_ms:.0f} OpenCLIP) "
          f"= {per_step_ours / per_step_std:.2f}x")


def state_check(args: argparse.Namespace, clip_ms: float) -> None:
    """Print section 4."""
    print("\nCPU driving check on Town05: dreamer_std on the state vs sem_adv_aux on dict, keys 'state'")
    step_ms, times = state_check_ms(args.threads, args.updates, args.env_steps)
    print("| variant | observation | ms/env step | median ms/update | min ms/update |")
    print("| --- | --- | --- | --- | --- |")
    for name, obs in (("dreamer_std", "state"), ("sem_adv_aux", "dict")):
        values = times[name]
        med, low = statistics.median(values), min(values)
        print(f"| {name} | {obs} | {step_ms[name]:.1f} | {med:.0f} | {low:.0f} |")
    std, ours = statistics.median(times["dreamer_std"]), statistics.median(times["sem_adv_aux"])
    pairs = [b / a for a, b in zip(times["dreamer_std"], times["sem_adv_aux"], strict=True)]
    print(f"sem_adv_aux / dreamer_std per update: {ours / std:.2f}x by medians, "
          f"{statistics.median(pairs):.2f}x median of back-to-back pairs")
    per = STATE_TRAIN_RATIO / (16 * 32)  # updates per env step at the preset's ratio, debug batch 16 x 32
    per_std = step_ms["dreamer_std"] + per * std
    per_ours = step_ms["sem_adv_aux"] + per * ours + clip_ms
    print(f"per env step at train ratio {STATE_TRAIN_RATIO} ({per:g} updates/step): "
          f"dreamer_std {per_std:.0f} ms ({step_ms['dreamer_std']:.0f} env + {per * std:.0f} update), "
          f"sem_adv_aux {per_ours:.0f} ms "
          f"({step_ms['sem_adv_aux']:.0f} env + {per * ours:.0f} update + {clip_ms:.0f} OpenCLIP) "
          f"= {per_ours / per_std:.2f}x")


if __name__ == "__main__":
    main()
