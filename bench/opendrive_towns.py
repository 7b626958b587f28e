"""The real CARLA towns from OpenDRIVE: counts, conversion and cache-load time, errors against carla.Map.

    .venv/bin/python bench/opendrive_towns.py               # all seven towns
    .venv/bin/python bench/opendrive_towns.py Town03 --spacing 1.0

Per town: roads, junctions, lanes by OpenDRIVE type, lanes in the highway-env graph (by class) and
in junctions, markings; the time to parse, to build the lanes and network, to build the ``Town``
(lane index, generated scenery and deck ceilings included) and to load the conversion from a
fresh disk cache (in a temporary folder);
and, when the ``carla`` package is importable, the largest centre-line and width differences
from ``carla.Map`` waypoints every ``--spacing`` metres and the topology edges missing here.
Figures are printed, never asserted. Timings on a shared machine are noisy: ``uptime`` is printed.
"""

from __future__ import annotations

import argparse
import collections
import gzip
import math
import os
import tempfile
import time
from pathlib import Path

from town_gym.towns.opendrive.carla_towns import CARLA_TOWNS, find_opendrive, load_opendrive_town
from town_gym.towns.opendrive.convert import build_opendrive_town
from town_gym.towns.opendrive.network import build_network, missing_topology_edges
from town_gym.towns.opendrive.parser import parse_opendrive, read_xodr
from town_gym.towns.opendrive.scenery import STYLES


def carla_errors(net, name: str, path: Path, spacing: float) -> tuple[float, float, float, int, int, int]:
    import carla

    ref = carla.Map(name, gzip.open(path, "rt").read() if path.suffix == ".gz" else path.read_text())
    pos = wid = dz = 0.0
    n = 0
    for w in ref.generate_waypoints(spacing):
        if (str(w.road_id), w.section_id) in net.degenerate_sections:
            continue
        nl = net.lane_of(w.road_id, w.section_id, w.lane_id)
        s = nl.lane_s(w.s)
        p = nl.lane.position(s, 0.0)
        loc = w.transform.location
        pos = max(pos, math.hypot(p[0] - loc.x, p[1] + loc.y))
        wid = max(wid, abs(nl.lane.width_at(s) - w.lane_width))
        dz = max(dz, abs(nl.height_at(s) - loc.z))
        n += 1
    theirs, missing = missing_topology_edges(net, ref.get_topology())
    return pos, wid, dz, n, len(theirs), len(missing)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("towns", nargs="*", default=list(CARLA_TOWNS))
    ap.add_argument("--spacing", type=float, default=2.0, help="carla.Map waypoint spacing, m")
    args = ap.parse_args()
    try:
        import carla  # noqa: F401

        have_carla = True
    except ImportError:
        have_carla = False
        print("carla not importable: no reference errors")
    print(f"uptime: {os.popen('uptime').read().strip()}")
    for name in args.towns:
        path = find_opendrive(name)
        t0 = time.perf_counter()
        od = parse_opendrive(read_xodr(path)[0], source=path.name)
        t1 = time.perf_counter()
        net = build_network(od)
        t2 = time.perf_counter()
        town = build_opendrive_town(net, f"Carla{name}", style=STYLES[name])
        t3 = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:
            load_opendrive_town(path, f"Carla{name}", directory=Path(tmp), style=STYLES[name])
            t4 = time.perf_counter()
            load_opendrive_town(path, f"Carla{name}", directory=Path(tmp), style=STYLES[name])
            t5 = time.perf_counter()
        types = collections.Counter(nl.type for nl in net.lanes.values())
        classes = collections.Counter(type(nl.lane).__name__ for nl in net.lanes.values() if nl.lane_id)
        xmin, ymin, xmax, ymax = town.bounds
        print(
            f"{name}: {len(od.roads)} roads, {len(od.junctions)} junctions, "
            f"{len(net.degenerate_sections)} lane sections < 1 um; "
            f"extent {xmax - xmin:.0f} x {ymax - ymin:.0f} m"
        )
        print(f"  lanes by type: {dict(sorted(types.items(), key=lambda kv: -kv[1]))}")
        print(
            f"  graph lanes: {len(town.lane_ids)} ({dict(classes)}), "
            f"{len(town.junction_lanes)} in junctions; "
            f"{len(town.surfaces)} surfaces, {len(town.markings)} markings"
        )
        kinds = collections.Counter(st.kind for st in town.structures)
        heights = [c.height for c in town.ceilings]
        print(
            f"  scenery: {kinds.get('building', 0)} buildings, {kinds.get('pole', 0)} poles; "
            f"{len(town.ceilings)} deck ceilings"
            + (f" (underside {min(heights):.1f}-{max(heights):.1f} m)" if heights else "")
        )
        print(
            f"  parse {t1 - t0:.2f} s, lanes+network {t2 - t1:.2f} s, town {t3 - t2:.2f} s "
            f"(all {t3 - t0:.2f} s); cold cached build {t4 - t3:.2f} s; cache load {t5 - t4:.2f} s"
        )
        if have_carla:
            pos, wid, dz, n, n_top, missing = carla_errors(net, name, path, args.spacing)
            print(
                f"  vs carla.Map: {n} waypoints every {args.spacing} m: "
                f"centre-line error max {100 * pos:.2f} cm, "
                f"width error max {100 * wid:.3f} cm, height error max {100 * dz:.2f} cm; "
                f"topology {n_top} edges, {missing} missing"
            )


if __name__ == "__main__":
    main()
