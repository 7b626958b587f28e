"""Disk size and write time of the replay that every training checkpoint saves (DreamerV3 agents).

    .venv/bin/python bench/replay_size.py                  # 10,000 steps of the 128 x 128 camera
    .venv/bin/python bench/replay_size.py --steps 2000 --clip-frames 200

The privileged route follower drives the source towns with the paper's front camera (its frames
change along the route, as a learning agent's do) and the steps go into replays with exactly the
fields the agents store: ``dreamer_std`` (frame, one-hot action of 147, reward, flags) and
``sem_adv_aux`` (plus the float16 OpenCLIP ViT-B-32 embedding of each frame and the town label).
Each replay is written with :meth:`Replay.save_chunks` as a checkpoint writes it (compressed chunk
files of 1000 steps plus a manifest); then more steps are added and saved again, to show that a
later checkpoint writes only the new chunks.

Embedding a frame takes about 0.15 s on one CPU core, so only ``--clip-frames`` frames are really
embedded (a randomly initialised ViT-B-32: no weights can be downloaded here) and their
embeddings are reused cyclically for the other steps. Chunks compress independently and a repeat
lies a whole chunk (1000 steps, 1 MB of embeddings) away, far beyond zlib's 32 KB window, so the
per-chunk sizes are what real embeddings give. Prints Markdown.
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from cli import environment, registry
from dreamer_plugin.replay import CHUNK_STEPS, Replay, chunk_dir
from town_gym.vehicle.follower import RouteFollower

MB = 1e6


def drive(steps: int, seed: int = 0):
    """Follower episodes over the source towns with the 128 x 128 camera: frames, actions, rewards, flags."""
    env = environment.make_env(environment.SOURCE_ENV_ID, {"observation": "camera"}, training=True)
    follower = RouteFollower()
    rng = np.random.default_rng(seed)
    frames = np.empty((steps, *env.observation_space.shape), np.uint8)
    actions = np.zeros(steps, np.int64)
    rewards = np.zeros(steps, np.float32)
    first = np.zeros(steps, bool)
    labels = np.zeros(steps, np.int64)
    obs, info = env.reset(seed=seed)
    follower.reset()
    start = True
    for t in range(steps):
        a = follower.act(env.unwrapped) if rng.random() > 0.1 else int(rng.integers(147))  # some noise
        frames[t], actions[t], first[t], labels[t] = obs, a, start, info["domain_label"]
        obs, r, term, trunc, info = env.step(a)
        rewards[t], start = r, term or trunc
        if start:
            obs, info = env.reset()
            follower.reset()
    env.close()
    return frames, actions, rewards, first, labels


def fields_of(algo: str) -> dict:
    """The replay fields of ``algo`` at the paper's camera (debug networks: fields do not depend on size)."""
    cls = registry.get_algorithm(algo).load()
    env = environment.make_env(environment.SOURCE_ENV_ID, {"observation": "camera"}, training=True)
    model = cls("CnnPolicy", env, size="debug", clip_pretrained=None, replay_capacity=100)
    fields = dict(model.replay_buffer.fields)
    env.close()
    return fields


def folder_bytes(folder: Path, names: set[str] | None = None) -> int:
    return sum(p.stat().st_size for p in folder.iterdir() if names is None or p.name in names)


def measure(algo: str, data, clip, steps: int, extra: int, out: Path):
    fields = fields_of(algo)
    frames, actions, rewards, first, labels = data
    replay = Replay(steps + extra, 1, fields)
    key = next(k for k in fields if k.startswith("obs/"))
    if tuple(fields[key].shape) != frames.shape[1:]:  # SB3's VecTransposeImage: the agent stores (C, H, W)
        frames = frames.transpose(0, 3, 1, 2)
    assert tuple(fields[key].shape) == frames.shape[1:]

    def add(t):
        step = {key: frames[t % len(frames)][None], "reward": rewards[t % len(frames)][None]}
        step["action"] = np.eye(147, dtype=np.float32)[actions[t % len(frames)]][None]
        step["is_first"] = first[t % len(frames)][None]
        if "clip_embed" in fields:
            step["clip_embed"] = clip[t % len(clip)][None]
        if "town_label" in fields:
            step["town_label"] = labels[t % len(frames)][None]
            step["town_mask"] = np.ones(1, np.float32)
        replay.add({k: v for k, v in step.items() if k in fields})

    for t in range(steps):
        add(t)
    raw = sum(v[:, :steps].nbytes for v in replay.data.values())
    t0 = time.perf_counter()
    m1 = replay.save_chunks(out / f"{algo}" / f"step_{steps}.replay.json")
    t_first = time.perf_counter() - t0
    folder = chunk_dir(m1)
    first_bytes = folder_bytes(folder)
    before = {p.name for p in folder.iterdir()}
    for t in range(steps, steps + extra):
        add(t)
    t0 = time.perf_counter()
    replay.save_chunks(out / f"{algo}" / f"step_{steps + extra}.replay.json")
    t_second = time.perf_counter() - t0
    new = {p.name for p in folder.iterdir()} - before
    return {
        "algo": algo,
        "fields": ", ".join(f"{k} {v.dtype}{list(v.shape)}" for k, v in fields.items()),
        "raw_mb": raw / MB,
        "disk_mb": first_bytes / MB,
        "write_s": t_first,
        "second_mb": folder_bytes(folder, new) / MB,
        "second_s": t_second,
        "n_new": len(new),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=10_000, help="steps in the first checkpoint's replay")
    ap.add_argument("--extra", type=int, default=2_500, help="steps added before the second save")
    ap.add_argument("--clip-frames", type=int, default=1_000, help="frames really embedded by OpenCLIP")
    args = ap.parse_args()
    import torch

    torch.set_num_threads(1)
    t0 = time.perf_counter()
    data = drive(args.steps + args.extra)
    t_drive = time.perf_counter() - t0
    from dreamer_plugin.auxiliary.clip_targets import OpenClipEmbedder

    t0 = time.perf_counter()
    clip = OpenClipEmbedder(pretrained=None).embed(data[0][: args.clip_frames])
    t_clip = time.perf_counter() - t0
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for algo in ("dreamer_std", "sem_adv_aux"):
            rows.append(measure(algo, data, clip, args.steps, args.extra, Path(tmp)))
    print(f"python {platform.python_version()}, numpy {np.__version__}; chunk {CHUNK_STEPS} steps")
    print(
        f"drove {len(data[0])} camera steps in {t_drive:.0f} s; "
        f"embedded {len(clip)} frames in {t_clip:.0f} s"
    )
    print()
    print(f"| agent | in memory, {args.steps} steps (MB) | on disk (MB) | ratio | write (s) "
          f"| {args.extra} more steps: written (MB) | files | write (s) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(
            f"| {r['algo']} | {r['raw_mb']:.1f} | {r['disk_mb']:.1f} | {r['raw_mb'] / r['disk_mb']:.1f}x "
            f"| {r['write_s']:.1f} | {r['second_mb']:.1f} | {r['n_new']} | {r['second_s']:.1f} |"
        )
    print()
    for r in rows:
        print(f"- {r['algo']} fields: {r['fields']}")


if __name__ == "__main__":
    main()
