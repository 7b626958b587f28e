"""The town cache is data only: a round trip keeps the look-ups, pickles never run, one build per machine."""

from __future__ import annotations

import gzip
import io
import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from town_gym.towns.opendrive import store
from town_gym.towns.opendrive.carla_towns import (
    STYLES,
    cache_entry,
    find_opendrive,
    load_opendrive_town,
    open_opendrive_town,
)

ROOT = Path(__file__).resolve().parents[2]
_LANE = (
    '<lane id="{}" type="driving"><width sOffset="0" a="3.5" b="0" c="0" d="0"/>'
    '<roadMark sOffset="0" type="broken" color="white" width="0.125"/></lane>'
)
SNIPPET = (  # one straight 30 m road, a lane each way
    '<?xml version="1.0"?><OpenDRIVE><header revMajor="1" revMinor="4"/>'
    '<road id="1" length="30" junction="-1"><link></link><planView>'
    '<geometry s="0" x="0" y="0" hdg="0" length="30"><line/></geometry></planView>'
    '<lanes><laneOffset s="0" a="0" b="0" c="0" d="0"/><laneSection s="0">'
    f'<left>{_LANE.format(1)}</left><center><lane id="0" type="none"/></center>'
    f'<right>{_LANE.format(-1)}</right></laneSection></lanes></road></OpenDRIVE>'
)


@pytest.fixture
def snippet(tmp_path):
    path = tmp_path / "two.xodr.gz"
    path.write_bytes(gzip.compress(SNIPPET.encode()))
    return path


def test_a_real_town_round_trips_with_its_network():
    got = open_opendrive_town(find_opendrive("Town03"), "CarlaTown03", style=STYLES["Town03"])  # no routes
    town, net = got.town, got.network
    st = store.Store(io.BytesIO(store.dumps({"town": town, "network": net})))
    town2 = st.part("town")
    net2 = st.part("network")
    assert town2.lane_ids == town.lane_ids and town2.bounds == town.bounds
    assert town2.successor_links == town.successor_links and town2.junction_lanes == town.junction_lanes
    lid = town.lane_ids[100]
    assert net2.lanes[net2.keys[lid]].lane is town2.lane(lid)  # shared objects stay shared
    rng = np.random.default_rng(0)
    xmin, ymin, xmax, ymax = town.bounds
    for x, y in zip(rng.uniform(xmin, xmax, 300), rng.uniform(ymin, ymax, 300), strict=True):
        assert town2.locate(x, y) == town.locate(x, y)
        assert town2.closest_lane(x, y) == town.closest_lane(x, y)
    for a, b in zip(town.structures[:50], town2.structures[:50], strict=True):
        assert a.kind == b.kind and np.array_equal(a.polygon, b.polygon) and a.height == b.height
    assert [m.kind for m in town2.markings] == [m.kind for m in town.markings]


class _Payload:
    """A pickle that, if unpickled, creates ``path`` (what a crafted cache file could do)."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


def test_a_crafted_pickle_in_the_cache_is_never_run(snippet, tmp_path, caplog):
    cache = tmp_path / "cache"
    target = cache_entry(snippet, "Two", directory=cache)
    cache.mkdir()
    ran = tmp_path / "ran"
    target.write_bytes(pickle.dumps(_Payload(ran)))  # under the entry's own name
    (cache / "Two-0123456789abcdef01234567.pkl").write_bytes(pickle.dumps(_Payload(ran)))  # old format
    np.savez(cache / "x.npz", format=np.array([_Payload(ran)], dtype=object))
    with pytest.raises(store.StoreError, match="^not a town store"):
        store.Store(cache / "x.npz")  # an npz whose members are pickles
    with caplog.at_level("WARNING"):
        _, town = load_opendrive_town(snippet, "Two", directory=cache)
    assert not ran.exists()
    assert "does not read" in caplog.text
    assert len(town.lane_ids) == 2 and not list(cache.glob("*.pkl"))  # rebuilt; the old entry deleted
    assert store.Store(target).part("town").lane_ids == town.lane_ids


def test_a_store_holds_only_known_classes(snippet):
    with pytest.raises(store.StoreError, match=r"cannot store an object of .*_Payload"):
        store.dumps({"town": _Payload("x")})
    _, town = load_opendrive_town(snippet, "Two", cache=False)
    good = store.dumps({"town": town})
    with np.load(io.BytesIO(good)) as z:
        members = {k: z[k] for k in z.files}
    head, tree = json.loads(members["part_town"].tobytes())
    head["h"][0][0] = "Popen"  # a class the format may not name
    members["part_town"] = np.frombuffer(json.dumps([head, tree]).encode(), dtype=np.uint8)
    buf = io.BytesIO()
    np.savez(buf, **members)
    buf.seek(0)
    with pytest.raises(store.StoreError, match="names the class 'Popen'"):
        store.Store(buf).part("town")


_WORKER = r"""
import sys, time
from town_gym.towns.opendrive import carla_towns
original = carla_towns._convert
def slow(*args):
    time.sleep(1.0)  # a town's conversion takes seconds: the others must wait, not convert too
    print("converted", flush=True)
    return original(*args)
carla_towns._convert = slow
_, town = carla_towns.load_opendrive_town(sys.argv[1], "Two", directory=sys.argv[2])
print(len(town.lane_ids), flush=True)
"""


def test_processes_that_start_together_convert_once(snippet, tmp_path):
    """Four processes on an empty cache (a SubprocVecEnv's workers): one converts, three load."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    procs = [
        subprocess.Popen([sys.executable, "-c", _WORKER, str(snippet), str(tmp_path / "cache")], env=env,
                         stdout=subprocess.PIPE, text=True)
        for _ in range(4)
    ]
    outs = [p.communicate(timeout=300)[0].split() for p in procs]
    assert all(p.returncode == 0 for p in procs)
    assert sum(o.count("converted") for o in outs) == 1
    assert all(o[-1] == "2" for o in outs)
    assert len(list((tmp_path / "cache").glob("Two-*.npz"))) == 1
