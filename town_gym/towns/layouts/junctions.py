"""Junctions and roundabouts of the town builders (mixed into ``builder.TownBuilder``).

A *junction* joins road ends and creates connector lanes (straights for through movements, arcs for
turns, radius >= 8 m by construction of the junction size), records them as junction lanes, and
adds the junction's road surface, rounded corner curbs and sidewalks and stop lines.
"""

from __future__ import annotations

import math

import numpy as np
from highway_env.road.lane import PolyLaneFixedWidth

from town_gym.angles import wrap_angle
from town_gym.road.town import LaneId, Marking, Structure, Surface, ccw
from town_gym.towns.layouts.geometry import (
    CURB,
    LANE_WIDTH,
    NO_LINES,
    SIDEWALK,
    arc_lane,
    connector_pieces,
    convex_hull,
    corner_curve,
)
from town_gym.towns.layouts.roads import Road


class JunctionBuilder:
    """Connectors, junctions, roundabouts: the junction half of :class:`~.builder.TownBuilder`.

    Its methods work on the builder's network, roads, junction lanes, connectors, surfaces and
    markings; only :class:`~town_gym.towns.layouts.builder.TownBuilder` inherits it.
    """

    def connect(self, in_id: LaneId, out_id: LaneId) -> list[LaneId]:
        """Add a connector lane (one or more pieces) from the end of one lane to the start of another."""
        key = (in_id, out_id)
        if key in self.connectors:
            return self.connectors[key]
        a, b = self.lane(in_id), self.lane(out_id)
        p0, h0 = a.position(a.length, 0.0), a.heading_at(a.length)
        p1, h1 = b.position(0.0, 0.0), b.heading_at(0.0)
        pieces = connector_pieces(p0, h0, p1, h1)
        n0, n1 = in_id[1], out_id[0]
        existing = len(self.net.graph.get(n0, {}).get(n1, []))
        ids: list[LaneId] = []
        if isinstance(pieces, np.ndarray):
            lanes = [PolyLaneFixedWidth([tuple(p) for p in pieces], width=LANE_WIDTH, line_types=NO_LINES)]
        else:
            lanes = [p.lane(0.0, reverse=False) for p in pieces]
            for p in pieces:
                if p.curvature != 0.0:
                    self.min_connector_radius = min(self.min_connector_radius, 1.0 / abs(p.curvature))
        if len(lanes) == 1:
            self.net.add_lane(n0, n1, lanes[0])
            ids.append((n0, n1, existing))
        else:
            m = self._multi.get((n0, n1), 0)
            self._multi[(n0, n1)] = m + 1
            tag = f"{n0}~{n1}.{m}"
            nodes = [n0] + [f"{tag}.{j}" for j in range(1, len(lanes))] + [n1]
            for j, lane in enumerate(lanes):
                a_, b_ = nodes[j], nodes[j + 1]
                idx = len(self.net.graph.get(a_, {}).get(b_, []))
                self.net.add_lane(a_, b_, lane)
                ids.append((a_, b_, idx))
        self.junction_lanes.extend(ids)
        self.connectors[key] = ids
        return ids

    def junction(
        self,
        name: str,
        legs: list[tuple[Road, str]],
        *,
        forbid: tuple = (),
        turns: tuple[str, ...] = ("through", "left", "right"),
        stop_lines: bool = True,
        sidewalk: bool | None = None,
        through_lanes: str = "all",
        uturns: tuple[tuple[int, int, int], ...] = (),
        surface: bool = True,
        max_turn_deg: float = 160.0,
    ) -> None:
        """Join road ends with connector lanes and paint the junction area.

        Args:
            name: junction name (for error messages).
            legs: (road, end) pairs, end ``"A"`` (road start) or ``"B"`` (road end).
            forbid: (from_leg, to_leg) index pairs with no connector (e.g. a banned left turn).
            turns: the movement kinds to create.
            stop_lines: paint stop lines across the incoming lanes.
            sidewalk: corner sidewalks (default: when both legs have sidewalks).
            through_lanes: ``"all"`` (lane i to lane i) or ``"inner"`` (only lane 0).
            uturns: (leg, in_lane, out_lane) U-turns through a median at a leg (both lanes at
                the same mouth; radius = half the distance between them).
            surface: paint the junction's road polygon and corners.
            max_turn_deg: sharper turns get no connector, degrees.
        """
        info = []
        for road, end in legs:
            t = 0.0 if end == "A" else road.length
            ref = road.point(t)
            h = road.heading(t)
            u = h if end == "A" else h + math.pi  # outward direction
            # edge points seen looking outward: left of u and right of u
            if end == "A":
                plus, minus = road.point(t, road.left_edge), road.point(t, road.right_edge)
            else:
                plus, minus = road.point(t, road.right_edge), road.point(t, road.left_edge)
            info.append(
                dict(
                    road=road,
                    end=end,
                    ref=ref,
                    u=wrap_angle(u),
                    plus=plus,
                    minus=minus,
                    lin=self.lanes_in(road, end),
                    lout=self.lanes_out(road, end),
                )
            )
        forbid = {tuple(f) for f in forbid}
        for ia, la in enumerate(info):
            for ib, lb in enumerate(info):
                if ia == ib or (ia, ib) in forbid or not la["lin"] or not lb["lout"]:
                    continue
                h_in = wrap_angle(la["u"] + math.pi)
                h_out = lb["u"]
                th = wrap_angle(h_out - h_in)
                if abs(th) > math.radians(max_turn_deg):
                    continue
                kind = "through" if abs(th) < math.radians(35) else ("left" if th > 0 else "right")
                if kind not in turns:
                    continue
                lin, lout = la["lin"], lb["lout"]
                if kind == "through":
                    n = min(len(lin), len(lout)) if through_lanes == "all" else 1
                    pairs = [(lin[i], lout[i]) for i in range(n)]
                elif kind == "left":
                    pairs = [(lin[0], lout[0])]
                else:
                    pairs = [(lin[-1], lout[-1])]
                for p, q in pairs:
                    self.connect(p, q)
        for leg, i_in, i_out in uturns:
            self.connect(info[leg]["lin"][i_in], info[leg]["lout"][i_out])
        if not surface:
            return
        # surface: polygon through the mouth corners with rounded corners between legs
        centroid = np.mean([a["ref"] for a in info], axis=0)
        order = sorted(
            range(len(info)),
            key=lambda k: math.atan2(*(info[k]["ref"] - centroid)[::-1]) if len(info) > 2 else info[k]["u"],
        )
        poly = []
        for n, k in enumerate(order):
            a = info[k]
            b = info[order[(n + 1) % len(order)]]
            poly += [a["minus"], a["plus"]]
            if len(order) == 1:
                continue
            corner = corner_curve(a["plus"], a["u"], b["minus"], b["u"])
            poly += list(corner[1:-1])
            has_walk = a["road"].sidewalk and b["road"].sidewalk if sidewalk is None else sidewalk
            if has_walk and len(corner) >= 2:
                self._corner_walk(corner)
        poly = np.array(poly)
        self.road_surfaces.append(Surface("road", ccw(poly)))
        self.junction_polys.append(poly)
        if stop_lines:
            for a in info:
                road, end = a["road"], a["end"]
                if not a["lin"]:
                    continue
                t = road.length - 1.0 if end == "B" else 1.0
                if end == "B":
                    o0, o1 = -road.median / 2, road.right_edge
                else:
                    o0, o1 = road.median / 2, road.left_edge
                self.markings.append(
                    Marking("stop_line", np.array([road.point(t, o0), road.point(t, o1)]), width=0.4)
                )

    def _corner_walk(self, corner: np.ndarray) -> None:
        d = np.gradient(corner, axis=0)
        n = np.stack([d[:, 1], -d[:, 0]], axis=1)  # right of the walking direction = outwards
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        outer = corner + n * (SIDEWALK + CURB)
        curb = corner + n * CURB
        self.side_surfaces.append(Surface("sidewalk", ccw(np.concatenate([corner, outer[::-1]]))))
        self.curbs.append(Surface("curb", ccw(np.concatenate([corner, curb[::-1]]))))

    # ---- roundabout ------------------------------------------------------------------------
    def roundabout(
        self,
        name: str,
        center: tuple[float, float],
        radius: float,
        legs: list[tuple[Road, str]],
        n_ring: int = 2,
        gap_deg: float = 14.0,
    ) -> None:
        """A one-way counter-clockwise roundabout joining road ends.

        Args:
            name: its name (ring node names derive from it).
            center: centre, metres.
            radius: radius of the ring's inner edge, metres.
            legs: (road, end) pairs whose ends point at the centre.
            n_ring: ring lanes (0 inner).
            gap_deg: angle between a leg's axis and its entry / exit points on the ring, degrees.
        """
        c = np.asarray(center, dtype=float)
        angles = []
        for road, end in legs:
            t = 0.0 if end == "A" else road.length
            p = road.point(t)
            angles.append(math.atan2(p[1] - c[1], p[0] - c[0]))
        order = sorted(range(len(legs)), key=lambda k: angles[k])
        gap = math.radians(gap_deg)
        nodes = []  # (angle, node name, kind, leg)
        for k in order:
            nodes.append((angles[k] - gap, f"{name}:x{k}", "exit", k))
            nodes.append((angles[k] + gap, f"{name}:e{k}", "entry", k))
        nodes.sort(key=lambda z: z[0])
        ring_ids: dict[str, list[LaneId]] = {}
        for m, (phi, node, _, _) in enumerate(nodes):
            phi_n, node_n = nodes[(m + 1) % len(nodes)][:2]
            if phi_n <= phi:
                phi_n += 2 * math.pi
            for i in range(n_ring):
                r = radius + (i + 0.5) * LANE_WIDTH
                lane = arc_lane(c, r, phi, phi_n)
                idx = len(self.net.graph.get(node, {}).get(node_n, []))
                self.net.add_lane(node, node_n, lane)
                lid = (node, node_n, idx)
                self.junction_lanes.append(lid)
                ring_ids.setdefault(node, []).append(lid)
        self.ring_lanes[name] = ring_ids
        for _phi, node, kind, k in nodes:
            road, end = legs[k]
            if kind == "entry":
                lins = self.lanes_in(road, end)
                for i, lin in enumerate(lins[-n_ring:]):
                    self.connect(lin, ring_ids[node][i + max(0, n_ring - len(lins))])
            else:
                louts = self.lanes_out(road, end)
                for i, lout in enumerate(louts[-n_ring:]):
                    ring_i = i + max(0, n_ring - len(louts))
                    arriving = [
                        lid
                        for lids in ring_ids.values()
                        for lid in lids
                        if lid[1] == node and lid[2] == ring_i
                    ]
                    self.connect(arriving[0], lout)
        r_out = radius + n_ring * LANE_WIDTH
        # surfaces: outer disc of road (under the legs), island with curb and grass
        ring = np.array(
            [c + r_out * np.array([math.cos(a), math.sin(a)]) for a in np.linspace(0, 2 * math.pi, 97)[:-1]]
        )
        poly = []
        for k in order:
            road, end = legs[k]
            t = 0.0 if end == "A" else road.length
            if end == "A":
                plus, minus = road.point(t, road.left_edge), road.point(t, road.right_edge)
            else:
                plus, minus = road.point(t, road.right_edge), road.point(t, road.left_edge)
            poly.append((minus, plus))
        # road area: convex hull of the ring and the leg mouths (rounded by the ring itself)
        pts = np.concatenate([ring] + [np.array(pm) for pm in poly])
        hull = convex_hull(pts)
        self.road_surfaces.append(Surface("road", hull))
        self.junction_polys.append(hull)

        # sidewalks along the hull between consecutive legs (from one leg's left corner to the
        # next leg's right corner, counter-clockwise)
        def hull_index(p):
            return int(np.argmin(np.hypot(*(hull - p).T)))

        for n_leg in range(len(poly)):
            a = hull_index(poly[n_leg][1])
            z = hull_index(poly[(n_leg + 1) % len(poly)][0])
            idx = [a]
            while idx[-1] != z and len(idx) <= len(hull):
                idx.append((idx[-1] + 1) % len(hull))
            chain = hull[idx]
            if len(chain) >= 2:
                dense = np.concatenate(
                    [np.linspace(chain[i], chain[i + 1], 4)[:-1] for i in range(len(chain) - 1)]
                    + [chain[-1:]]
                )
                self._corner_walk(dense)
        island = np.array(
            [c + radius * np.array([math.cos(a), math.sin(a)]) for a in np.linspace(0, 2 * math.pi, 73)[:-1]]
        )
        island_in = np.array(
            [
                c + (radius - CURB) * np.array([math.cos(a), math.sin(a)])
                for a in np.linspace(0, 2 * math.pi, 73)[:-1]
            ]
        )
        self.curbs.append(Surface("curb", island))
        self.curbs.append(Surface("grass", island_in))  # painted after (on top of) the curb disc
        # solid monument in the middle
        self.structures.append(
            Structure(
                "wall",
                np.array(
                    [
                        c + min(4.0, radius / 3) * np.array([math.cos(a), math.sin(a)])
                        for a in np.linspace(0, 2 * math.pi, 17)[:-1]
                    ]
                ),
                3.0,
            )
        )
