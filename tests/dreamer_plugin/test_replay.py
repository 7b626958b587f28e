import numpy as np
import pytest

from dreamer_plugin.replay import Replay
from dreamer_plugin.world_model import FieldSpec

FIELDS = {
    "t": FieldSpec((), "int64"),
    "episode": FieldSpec((), "int64"),
    "is_first": FieldSpec((), "bool"),
    "clip": FieldSpec((4,), "float16"),
}


def fill(replay, steps, n_envs, rng):
    """Write episodes of random length; return nothing, the data carries (episode, t) per step."""
    ep = np.zeros(n_envs, np.int64)
    t = np.zeros(n_envs, np.int64)
    for _ in range(steps):
        replay.add(
            {
                "t": t.copy(),
                "episode": ep * 10 + np.arange(n_envs),
                "is_first": t == 0,
                "clip": np.full((n_envs, 4), 0.5, np.float16),
            }
        )
        t += 1
        end = rng.random(n_envs) < 0.15
        ep[end] += 1
        t[end] = 0


@pytest.mark.parametrize("n_envs,capacity", [(1, 500), (3, 300), (2, 64)])
def test_chunks_never_cross_a_boundary_without_its_start_flag(n_envs, capacity):
    rng = np.random.default_rng(0)
    replay = Replay(capacity, n_envs, FIELDS, seed=1)
    fill(replay, 400, n_envs, rng)  # wraps the ring buffers
    assert len(replay) == min(400, capacity // n_envs) * n_envs
    for _ in range(20):
        b = replay.sample(8, 16)
        assert b["t"].shape == (8, 16) and b["clip"].shape == (8, 16, 4) and b["clip"].dtype == np.float16
        assert b["is_first"][:, 0].all()
        for row in range(8):
            ep, t, first = b["episode"][row], b["t"][row], b["is_first"][row]
            for k in range(1, 16):
                if ep[k] != ep[k - 1]:
                    assert first[k] and t[k] == 0  # a new episode always carries its start flag
                else:
                    assert t[k] == t[k - 1] + 1  # consecutive steps within an episode


def test_extra_fields_default_and_unknown_field():
    replay = Replay(100, 2, {**FIELDS, "label": FieldSpec((), "int64", default=-1)}, seed=0)
    replay.add({"t": np.zeros(2), "episode": np.zeros(2), "is_first": np.ones(2, bool)})
    assert (replay.data["label"][:, 0] == -1).all()
    with pytest.raises(KeyError, match="registered"):
        replay.add({"nope": np.zeros(2)})
    with pytest.raises(ValueError, match="no chunk"):
        replay.sample(2, 8)


def test_add_for_some_envs_only():
    replay = Replay(100, 3, FIELDS, seed=0)
    replay.add(
        {"t": np.array([7]), "episode": np.array([1]), "is_first": np.array([True])}, envs=np.array([2])
    )
    assert replay.count.tolist() == [0, 0, 1]
    assert replay.data["t"][2, 0] == 7


def test_save_load_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    a = Replay(200, 2, FIELDS, seed=3)
    fill(a, 150, 2, rng)
    path = a.save(tmp_path / "replay")
    assert path.suffix == ".npz" and path.exists()
    b = Replay(200, 2, FIELDS, seed=3)
    b.load(path)
    for k in FIELDS:
        np.testing.assert_array_equal(a.data[k], b.data[k])
    x, y = a.sample(4, 10), b.sample(4, 10)
    for k in FIELDS:
        np.testing.assert_array_equal(x[k], y[k])
    with pytest.raises(FileNotFoundError, match="save_replay"):
        b.load(tmp_path / "missing.npz")
    with pytest.raises(ValueError, match="env"):
        Replay(200, 3, FIELDS).load(path)


def test_a_replay_takes_no_memory_until_it_is_used():
    """An agent loaded only to act (a zoo agent) builds a replay it never writes: a 1M-step replay
    of 64 x 64 camera frames is 12 GB (here 200,000 steps: 2.5 GB), so its buffers wait for the first step."""
    import tracemalloc

    fields = {"is_first": FieldSpec((), "bool"), "image": FieldSpec((64, 64, 3), "uint8")}
    tracemalloc.start()
    try:
        replay = Replay(200_000, 1, fields, seed=0)
        assert tracemalloc.get_traced_memory()[1] < 2**20
        replay.add({"is_first": np.ones(1, bool), "image": np.full((1, 64, 64, 3), 7, np.uint8)})
        assert tracemalloc.get_traced_memory()[0] > 2 * 10**9  # the buffers exist once a step is stored
    finally:
        tracemalloc.stop()
    assert len(replay) == 1 and replay.data["image"][0, 0, 0, 0, 0] == 7
