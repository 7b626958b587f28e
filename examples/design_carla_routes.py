"""Search a real CARLA town for routes under the route rules; write ``town_gym/routes/carla_townNN.yaml``.

    python examples/design_carla_routes.py Town03 [--write] [--seed 0] [--max-check 80]
    python examples/design_carla_routes.py Town04 --noise-box --replace R0,R1 --enough 6 --write

How the routes are found (``docs/opendrive.md``, "Routes"):

1. **Candidates.** Every connected lane sequence of the town's graph (``Town.successors``) that
   starts on a non-junction lane and whose centre line from a start 2 m or more into the first
   lane to a goal on a non-junction last lane (10 m or more before its end) is 90-180 m long. The
   start is placed 20-40 m before the first junction or curve, the goal 30-45 m after the last one,
   so the car must turn and then drive on (a constant action's line or circle leaves the road).
2. **The route rules** of ``docs/routes.md``, by cost: the largest heading change is at least
   45 deg; the privileged follower completes the route with no collision; no line, circle or
   relaxing spiral from the start pose completes it (the model-free check of
   :mod:`town_gym.route_difficulty`); none of the 147 constant actions completes it in the environment.
3. **Choice.** Of the routes that pass, six are picked greedily for coverage: the town's required
   features first (Town03: its roundabout and its five-leg junction; Town04 and Town05: an overpass,
   when a candidate has one: none had in the files' runs), then spread over the town (start points
   40 m or more apart), lengths within 25 m of 130 m, then turn directions and kinds of junction not
   yet covered.
4. **Replacing some routes** (``--replace R0,R3``): the other routes of the file stay as they are;
   candidates that repeat one of them (same first and last lane) are dropped, the kept routes' tags
   count as covered and their starts as taken, and the preferred length is the one that brings the
   town's mean back towards 130 m. Candidates are checked nearest that length first, and
   ``--enough N`` stops the checks once N have passed. A route is only chosen when the six
   routes' mean length can still end within 115-145 m, and not when its start and goal both lie
   within 20 m of another route's (the same route). ``--partial`` writes the routes found even
   when fewer than asked (the other named routes stay as they are).

Each route's tags and one-line description come from what it passes: junctions (their number of
legs), turns, curves, the roundabout, raised lanes (3 m or more above the town's low roads),
highways (3 or more lanes one way), overpasses (the route passes under or over a deck: a point of
its lanes lies in one of the town's ceilings). The written file is what ``python -m town_gym.routes
--write-waypoints`` makes of it (the same writer, :func:`town_gym.routes.format_route_file`).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from town_gym import route_difficulty as rd
from town_gym.angles import wrap_angle
from town_gym.routes import (
    MAX_LENGTH,
    MIN_LENGTH,
    ROUTE_NAMES,
    build_route,
    format_route_file,
    route_file,
    route_table,
)
from town_gym.towns.opendrive.carla_towns import build_carla_town, get_carla_network, town_name

TURN_EVENT_DEG = 30.0  # deg: a junction passage or curve turning at least this much is a turn event
LEAD_IN = (20.0, 40.0)  # m of lane before the first turn event where the start may lie
LEAD_OUT = (30.0, 45.0)  # m after the last turn event where the goal may lie
BRIDGE_HEIGHT = 3.0  # m: lanes this high above the town's low roads (5th percentile) are tagged elevated
HIGHWAY_LANES = 3  # driving lanes one way from which a road is a highway
MEAN_LENGTH = 130.0  # m: the mean route length a town's six routes aim at (route rule 1: "mean about 130 m")
SAME_END = 20.0  # m: two routes whose starts and goals both lie this close are one route
MEAN_RANGE = (115.0, 145.0)  # m: the mean length a choice keeps to (the tests allow 110-150 m)

#: Features a town's routes must visit: name -> (centre x, y, radius), metres.
FEATURES: dict[str, dict[str, tuple[float, float, float]]] = {
    "Town03": {"roundabout": (0.0, 0.0, 30.0)},
}
#: Tags a town's six routes must include between them.
REQUIRED_TAGS: dict[str, tuple[str, ...]] = {
    "Town03": ("roundabout", "five_leg_junction"),
    "Town04": ("highway", "overpass"),
    "Town05": ("overpass", "left_turn"),
    "Town06": ("highway",),
}


@dataclass
class Candidate:
    """A lane sequence with a start and goal, and what it passes."""

    lanes: list
    s0: float
    s1: float
    tags: list
    description: str
    length: float


class Searcher:
    """Candidate routes of one real town (see the module docstring)."""

    def __init__(
        self, carla: str, lead_in: tuple[float, float] = LEAD_IN, lead_out: tuple[float, float] = LEAD_OUT
    ) -> None:
        self.carla = carla
        self.lead_in, self.lead_out = lead_in, lead_out
        self.name = town_name(carla)
        self.town = build_carla_town(self.name)
        self.net = get_carla_network(carla)
        self.key = {lid: k for lid, k in self.net.keys.items()}
        self.ids = self.town.lane_ids
        self.succ = {
            lid: [s for s in self.town.successors(lid) if s in self.town.lane_index.number]
            for lid in self.ids
        }
        self.length = {lid: float(self.town.lane(lid).length) for lid in self.ids}
        self.junction = {lid: self.net.lanes[self.key[lid]].junction for lid in self.ids}
        zs = [float(np.min(self.net.lanes[self.key[lid]].z)) for lid in self.ids]
        self.z0 = float(np.percentile(zs, 5))
        self.legs = self._junction_legs()
        self.lanes_one_way = self._lanes_one_way()

    def _junction_legs(self) -> dict[str, int]:
        legs: dict[str, set] = {}
        for lid in self.ids:
            j = self.junction[lid]
            if j == "-1":
                continue
            nl = self.net.lanes[self.key[lid]]
            for k in nl.successors + nl.predecessors:
                other = self.net.lanes.get(k)
                if other is not None and other.junction == "-1":
                    legs.setdefault(j, set()).add(k[0])
        return {j: len(v) for j, v in legs.items()}

    def _lanes_one_way(self) -> dict:
        count: dict = {}
        for lid in self.ids:
            road, sec, lane = self.key[lid]
            if self.net.lanes[self.key[lid]].type == "driving":
                side = lane > 0
                count[(road, sec, side)] = count.get((road, sec, side), 0) + 1
        return {
            lid: count.get((self.key[lid][0], self.key[lid][1], self.key[lid][2] > 0), 1) for lid in self.ids
        }

    def turn_of(self, lid) -> float:
        """Heading change along a lane, rad (positive left)."""
        lane = self.town.lane(lid)
        ss = np.linspace(0.0, lane.length, max(3, int(lane.length / 1.0)))
        h = np.unwrap([float(lane.heading_at(float(s))) for s in ss])
        return float(h[-1] - h[0])

    def sequences(self, rng: np.random.Generator, limit: int) -> list[list]:
        """Lane sequences from a non-junction lane, long enough for a route (depth-first, shuffled)."""
        out = []
        starts = [
            lid
            for lid in self.ids
            if self.junction[lid] == "-1" and self.length[lid] >= self.lead_in[0] + 2.0
        ]
        rng.shuffle(starts)
        per_start = max(20, limit // max(len(starts), 1))
        for first in starts:
            stack = [[first]]
            found = 0
            while stack and found < per_start:
                seq = stack.pop()
                run = sum(self.length[x] for x in seq[1:-1])  # between the first and the last lane
                last = seq[-1]
                if (
                    len(seq) > 2
                    and self.junction[last] == "-1"
                    and run + self.lead_in[1] + self.lead_out[1] >= MIN_LENGTH
                ):
                    out.append(seq)
                    found += 1
                if run > MAX_LENGTH:
                    continue
                nxt = [x for x in self.succ[last] if x not in seq]
                rng.shuffle(nxt)
                stack += [seq + [x] for x in nxt]
            if len(out) >= limit:
                break
        return out

    def candidate(self, seq: list, rng: np.random.Generator) -> Candidate | None:
        """Place start and goal on a sequence around its turn events, or None when it has none."""
        events = []  # (first lane index, last lane index, group, turn rad); group: junction or feature
        k = 0
        while k < len(seq):
            g = self.group(seq[k])
            if g is None:
                turn = self.turn_of(seq[k])
                if abs(math.degrees(turn)) >= TURN_EVENT_DEG:
                    events.append((k, k, None, turn))
                k += 1
                continue
            turn, a = 0.0, k
            while k < len(seq) and self.group(seq[k]) == g:
                turn += self.turn_of(seq[k])
                k += 1
            events.append((a, k - 1, g, turn if abs(math.degrees(turn)) >= TURN_EVENT_DEG else 0.0))
        turning = [e for e in events if e[3] != 0.0]
        if not turning:
            return None
        first_lane, last_lane = seq[0], seq[-1]
        if events and events[0][0] == 0 or self.junction[last_lane] != "-1":
            return None
        if turning[-1][1] == len(seq) - 1 or turning[0][0] == 0:
            return None
        lead = float(rng.uniform(*self.lead_in))
        # distance from the start of lane 0 to the first event
        before = sum(self.length[x] for x in seq[: turning[0][0]])
        s0 = max(2.5, before - lead)
        if s0 > self.length[first_lane] - 1.0:
            return None
        tail = float(rng.uniform(*self.lead_out))
        after_start = sum(self.length[x] for x in seq[turning[-1][1] + 1 : -1])
        s1 = tail - after_start
        if s1 < 0.0 or s1 > self.length[last_lane] - 10.0:
            return None
        length = sum(self.length[x] for x in seq[:-1]) - s0 + s1
        if not MIN_LENGTH + 2.0 <= length <= MAX_LENGTH - 2.0:
            return None
        tags, parts = self.describe(seq, events, s0)
        return Candidate(list(seq), s0, s1, tags, parts, length)

    def describe(self, seq, events, s0) -> tuple[list, str]:
        """Tags and a one-line description of a route from its events."""
        tags: list[str] = []
        words: list[str] = []
        start_dir = _compass(float(self.town.lane(seq[0]).heading_at(s0)))
        words.append(f"{start_dir.capitalize()}bound")
        if any(self.lanes_one_way[x] >= HIGHWAY_LANES and self.junction[x] == "-1" for x in seq):
            tags.append("highway")
        for _, _, g, turn in events:
            side = "left" if turn > 0 else "right"
            if g is None:
                tags.append("curve")
                words.append(f"a {abs(math.degrees(turn)):.0f} deg {side} curve")
                continue
            kind = self.junction_kind(g)
            what = kind.replace("_", " ").replace("five leg", "five-leg").replace("t junction", "T junction")
            if turn == 0.0:
                if kind in ("five_leg_junction", "roundabout"):
                    tags.append(kind)
                    words.append(f"straight through the {what}")
                continue
            tags += [kind, f"{side}_turn"]
            words.append(f"a {side} turn at the {what}" if kind != "roundabout" else "around the roundabout")
        zmax = max(float(np.max(self.net.lanes[self.key[x]].z)) for x in seq)
        if zmax - self.z0 >= BRIDGE_HEIGHT:
            tags.append("elevated")
            words.append(f"rising to {zmax - self.z0:.0f} m above the town's low roads")
        if self.crosses_deck(seq):
            tags.append("overpass")
            words.append("across an overpass")
        end_dir = _compass(float(self.town.lane(seq[-1]).heading_at(0.0)))
        words.append(f"{end_dir}bound")
        uniq = list(dict.fromkeys(tags))
        return uniq, ", ".join(words) + "."

    def before_decks(self, hops: int = 4) -> set:
        """Lanes from which a lane under or over a deck is at most ``hops`` lanes on."""
        deck = {lid for lid in self.ids if self.crosses_deck([lid])}
        pred: dict = {}
        for a, succ in self.succ.items():
            for b in succ:
                pred.setdefault(b, []).append(a)
        out, frontier = set(deck), set(deck)
        for _ in range(hops):
            frontier = {p for f in frontier for p in pred.get(f, [])} - out
            out |= frontier
        return out

    def crosses_deck(self, seq) -> bool:
        """Whether the lanes pass under or over a deck (a point of their centre lines in a ceiling)."""
        if not self.town.ceilings:
            return False
        pts = np.concatenate(
            [
                [self.town.lane(lid).position(float(v), 0.0) for v in np.arange(0.0, self.length[lid], 2.0)]
                for lid in seq
            ]
        )
        return any(_inside(pts, c.polygon).any() for c in self.town.ceilings)

    def group(self, lid) -> str | None:
        """What a lane belongs to: a feature of :data:`FEATURES` it lies in, its junction, or None."""
        p = self.town.lane(lid).position(0.5 * self.length[lid], 0.0)
        for name, (cx, cy, r) in FEATURES.get(self.carla, {}).items():
            if math.hypot(p[0] - cx, p[1] - cy) <= r:
                return name
        j = self.junction[lid]
        return None if j == "-1" else j

    def junction_kind(self, g: str) -> str:
        """Tag of a group: the feature's name, or the junction by its number of legs."""
        if g in FEATURES.get(self.carla, {}):
            return g
        legs = self.legs.get(g, 0)
        return {3: "t_junction", 4: "cross_junction", 5: "five_leg_junction"}.get(
            legs, f"junction_{legs}_legs"
        )

    def spec(self, c: Candidate) -> dict:
        """The file entry of a candidate (waypoints left to the writer)."""
        first, last = self.town.lane(c.lanes[0]), self.town.lane(c.lanes[-1])
        p0, p1 = first.position(c.s0, 0.0), last.position(c.s1, 0.0)
        h0 = math.degrees(wrap_angle(float(first.heading_at(c.s0))))
        return {
            "description": c.description,
            "tags": c.tags,
            "start": {"x": round(float(p0[0]), 2), "y": round(float(p0[1]), 2), "heading_deg": round(h0, 2)},
            "goal": {"x": round(float(p1[0]), 2), "y": round(float(p1[1]), 2)},
            "lanes": [list(x) for x in c.lanes],
            "waypoints": [],
        }


def _repeats(spec: dict, ends: Sequence[tuple[dict, dict]]) -> bool:
    """Whether a route's start and goal both lie within :data:`SAME_END` of another route's."""

    def near(a: dict, b: dict) -> bool:
        return math.hypot(a["x"] - b["x"], a["y"] - b["y"]) < SAME_END

    return any(near(spec["start"], s) and near(spec["goal"], g) for s, g in ends)


def _inside(pts: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd point-in-polygon test of each point, (N,) bool."""
    inside = np.zeros(len(pts), dtype=bool)
    for (ax, ay), (bx, by) in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        cross = (ay > pts[:, 1]) != (by > pts[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = ax + (pts[:, 1] - ay) * (bx - ax) / (by - ay)
        inside ^= cross & (pts[:, 0] < xc)
    return inside


def _compass(h: float) -> str:
    names = ["east", "north-east", "north", "north-west", "west", "south-west", "south", "south-east"]
    return names[int(round(math.degrees(h) / 45.0)) % 8]


def check(
    searcher: Searcher, env, driver, name: str, spec: dict, noise_box: bool = False
) -> tuple[bool, str]:
    """Build a candidate route and run the rules; ``(passed, why not)``.

    ``noise_box``: the model-free check from the 9 poses of the largest start-noise box too (the
    slow test ``test_no_curve_completes_a_route_from_the_noise_box``), not only the start pose.
    """
    town = searcher.town
    try:
        route = build_route(town, name, spec, check_waypoints=False)
    except ValueError as err:
        return False, str(err)
    town.routes[name] = route
    try:
        fo = rd.drive(env, name, rd.follower_policy())
        if not fo.success or fo.collisions:
            return False, f"follower {fo.termination}"
        box = (
            (rd.MAX_NOISE["start_lateral_noise"], rd.MAX_NOISE["start_heading_noise"])
            if noise_box
            else (0, 0)
        )
        if rd.ghost_successes(driver, route, rd.start_poses(route, *box)):
            return False, "a line, circle or spiral completes it"
        for a in range(rd.N_ACTIONS):
            if rd.drive(env, name, a).success:
                return False, f"constant action {a} completes it"
        return True, ""
    finally:
        del town.routes[name]
        env._refs.pop((env.config.towns[0], name), None)
        driver._refs.clear()


def choose(
    carla: str,
    passed: list[tuple[Candidate, dict]],
    n: int = 6,
    kept: Sequence[dict] = (),
    kept_length: float = 0.0,
) -> list[tuple[Candidate, dict]]:
    """Routes for coverage: required tags, then new tags, then spread (see the module docstring).

    Args:
        carla: the CARLA town name.
        passed: the candidates that passed the rules, with their file entries.
        n: how many to choose.
        kept: file entries of routes that stay (``--replace``): their tags count as covered and
            their start points as taken.
        kept_length: the kept routes' total length, m. With ``kept``, a candidate is only chosen
            when the six routes' mean can still end within :data:`MEAN_RANGE` and it does not
            repeat a route (:func:`_repeats`), and lengths near the one that brings the mean to
            :data:`MEAN_LENGTH` are preferred; without, the choice of the first search (lengths
            near :data:`MEAN_LENGTH`), which the shipped files of the untouched towns came from.
    """
    need = list(REQUIRED_TAGS.get(carla, ()))
    chosen: list[tuple[Candidate, dict]] = []
    pool = list(passed)
    total = len(kept) + n

    def admissible(item) -> bool:
        rest = sorted(c.length for c, _ in pool if c is not item[0])[: n - len(chosen) - 1]
        rest_long = sorted((c.length for c, _ in pool if c is not item[0]), reverse=True)
        low = kept_length + sum(c.length for c, _ in chosen) + item[0].length
        high = low + sum(rest_long[: n - len(chosen) - 1])
        return low + sum(rest) <= MEAN_RANGE[1] * total and high >= MEAN_RANGE[0] * total

    while pool and len(chosen) < n:
        left = n - len(chosen)
        target = (MEAN_LENGTH * total - kept_length - sum(c.length for c, _ in chosen)) / left
        if not kept:
            target = MEAN_LENGTH
        have = {t for c, _ in chosen for t in c.tags} | {t for s in kept for t in s["tags"]}
        starts = [np.array([s["start"]["x"], s["start"]["y"]]) for s in [*kept, *(s for _, s in chosen)]]

        def score(item, have=have, starts=starts, target=target):
            c, s = item
            req = sum(t in c.tags and t not in have for t in need)
            new = len(set(c.tags) - have)
            p = np.array([s["start"]["x"], s["start"]["y"]])
            far = min((float(np.hypot(*(p - q))) for q in starts), default=1e3)
            near = abs(c.length - target)
            return (req, min(far, 120.0) // 40.0, near <= 25.0, new, -near)

        ends = [(s["start"], s["goal"]) for s in [*kept, *(s for _, s in chosen)]]
        ok = [item for item in pool if admissible(item) and not _repeats(item[1], ends)] if kept else pool
        if not ok:
            break
        best = max(ok, key=score)
        chosen.append(best)
        pool.remove(best)
    return chosen


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("town", help="CARLA name, e.g. Town03")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-check", type=int, default=60, help="candidates checked in the environment")
    p.add_argument("--write", action="store_true", help="write town_gym/routes/carla_townNN.yaml")
    p.add_argument("--noise-box", action="store_true", help="model-free check from the start-noise box too")
    p.add_argument(
        "--lead-in",
        type=float,
        nargs=2,
        default=LEAD_IN,
        metavar=("MIN", "MAX"),
        help="m of lane before the first turn where the start may lie",
    )
    p.add_argument(
        "--lead-out",
        type=float,
        nargs=2,
        default=LEAD_OUT,
        metavar=("MIN", "MAX"),
        help="m after the last turn where the goal may lie",
    )
    p.add_argument(
        "--enough", type=int, default=0, help="stop checking once this many candidates passed (0: check all)"
    )
    p.add_argument(
        "--replace",
        default="",
        help="comma-separated routes of the town's file to replace (e.g. R0,R3); the others stay as they are",
    )
    p.add_argument(
        "--partial",
        action="store_true",
        help="with --replace: write the routes found even when fewer than asked; the rest stay as they are",
    )
    args = p.parse_args(argv)
    replace = [r for r in args.replace.split(",") if r]
    bad = [r for r in replace if r not in ROUTE_NAMES]
    if bad:
        p.error(f"--replace {args.replace!r}: {bad} are not route names (use {', '.join(ROUTE_NAMES)})")
    rng = np.random.default_rng(args.seed)
    t0 = time.perf_counter()
    searcher = Searcher(args.town, tuple(args.lead_in), tuple(args.lead_out))
    seqs = searcher.sequences(rng, 20000)
    cands = [c for c in (searcher.candidate(s, rng) for s in seqs) if c is not None]
    # one candidate per (first lane, last lane): many sequences differ only inside a junction
    uniq = {}
    for c in cands:
        uniq.setdefault((c.lanes[0], c.lanes[-1]), c)
    # --replace: the routes that stay, and no candidate that repeats one of them
    kept = {r: s for r, s in route_table(searcher.name).items() if r not in replace} if replace else {}
    taken = {(tuple(s["lanes"][0]), tuple(s["lanes"][-1])) for s in kept.values()}
    cands = [c for k, c in uniq.items() if (tuple(k[0]), tuple(k[1])) not in taken]
    slots = replace or list(ROUTE_NAMES)
    kept_length = sum(build_route(searcher.town, r, s).length for r, s in kept.items())
    target = (MEAN_LENGTH * len(ROUTE_NAMES) - kept_length) / len(slots)
    target = min(max(target, MIN_LENGTH + 2.0), MAX_LENGTH - 2.0)
    rng.shuffle(cands)
    need = REQUIRED_TAGS.get(args.town, ())
    if kept:  # required tags first, then (in 10 m steps) lengths near the target, so --enough keeps those
        cands.sort(key=lambda c: (-sum(t in c.tags for t in need), round(abs(c.length - target) / 10.0)))
    else:
        cands.sort(key=lambda c: -sum(t in c.tags for t in need))
    print(
        f"{searcher.name}: {len(seqs)} sequences, {len(cands)} candidates, target length {target:.0f} m "
        f"({time.perf_counter() - t0:.0f} s)"
    )
    from town_gym.env import TownDrivingEnv

    env = TownDrivingEnv(towns=(searcher.name,), observation="state")
    env._towns[searcher.name] = searcher.town  # the bare town the candidates are added to
    from town_gym.road.collision import StructureIndex
    from town_gym.road.lane_monitor import LaneMonitor

    env._structures[searcher.name] = StructureIndex(searcher.town.structures)
    env._monitors[searcher.name] = LaneMonitor(searcher.town)
    driver = rd.GhostDriver(searcher.town)
    passed = []
    for i, c in enumerate(cands[: args.max_check]):
        spec = searcher.spec(c)
        ok, why = check(searcher, env, driver, f"C{i}", spec, args.noise_box)
        print(f"  C{i}: {c.length:.0f} m {c.tags} {'PASS' if ok else why}", flush=True)
        if ok:
            passed.append((c, spec))
            if len(passed) == args.enough:
                break
    chosen = choose(args.town, passed, len(slots), list(kept.values()), kept_length)
    print(f"{len(passed)} passed; chosen ({time.perf_counter() - t0:.0f} s):")
    for r, (c, _) in zip(slots, chosen, strict=False):  # chosen may fall short: reported below
        print(f"  {r}: {c.length:.0f} m {c.tags}: {c.description}")
    if args.write:
        if len(chosen) < len(slots) and not args.partial:
            print(f"error: fewer than {len(slots)} routes passed; raise --max-check", file=sys.stderr)
            return 1
        if len(chosen) < len(slots):
            unfilled = slots[len(chosen) :]
            kept |= {r: route_table(searcher.name)[r] for r in unfilled}
            slots = slots[: len(chosen)]
            print(f"warning: {', '.join(unfilled)} kept as they were (rerun for them)", file=sys.stderr)
        town = searcher.town
        new = dict(zip(slots, (s for _, s in chosen), strict=True))
        routes = {r: build_route(town, r, kept[r]) for r in kept}  # kept ones: waypoints checked
        routes |= {r: build_route(town, r, s, check_waypoints=False) for r, s in new.items()}
        routes = {r: routes[r] for r in ROUTE_NAMES}
        path = route_file(searcher.name)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=path.name)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(format_route_file(town, routes))
        os.replace(tmp, path)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
