"""The town builder: collects roads, junctions and scenery and produces a :class:`~town_gym.road.town.Town`.

Roads are in :mod:`town_gym.towns.layouts.roads`, junctions and roundabouts in
:mod:`town_gym.towns.layouts.junctions`, the shared geometry in :mod:`town_gym.towns.layouts.geometry`.
"""

from __future__ import annotations

import math

import numpy as np
from highway_env.road.lane import AbstractLane
from highway_env.road.road import RoadNetwork

from town_gym.road.town import Ceiling, LaneId, Marking, Structure, Surface, Town, ccw
from town_gym.towns.layouts.geometry import CURB, LANE_WIDTH, SIDEWALK, Pen, box, dilate, rasterize
from town_gym.towns.layouts.junctions import JunctionBuilder
from town_gym.towns.layouts.roads import Road, strip, subtract_ranges


class TownBuilder(JunctionBuilder):
    """Collects roads, junctions and scenery and produces a :class:`~town_gym.road.town.Town`.

    Args:
        name: the town name.
        seed: seed of the town's private random generator (building sizes and heights).
    """

    def __init__(self, name: str, seed: int) -> None:
        self.name = name
        self.net = RoadNetwork()
        self.roads: dict[str, Road] = {}
        self.junction_lanes: list[LaneId] = []
        self.ground: list[Surface] = []  # painted first (water, grass, plazas)
        self.road_surfaces: list[Surface] = []
        self.side_surfaces: list[Surface] = []  # sidewalks then curbs
        self.curbs: list[Surface] = []
        self.markings: list[Marking] = []
        self.structures: list[Structure] = []
        self.ceilings: list[Ceiling] = []
        self.rng = np.random.default_rng(seed)
        self.junction_polys: list[np.ndarray] = []
        self.connectors: dict[tuple[LaneId, LaneId], list[LaneId]] = {}
        self.min_connector_radius = math.inf
        self._multi: dict[tuple[str, str], int] = {}
        self.ring_lanes: dict[str, dict[str, list[LaneId]]] = {}

    # ---- roads -----------------------------------------------------------------------------
    def road(
        self,
        name: str,
        pen: Pen,
        n_fwd: int,
        n_bwd: int,
        *,
        attach_a: tuple[Road, str] | None = None,
        attach_b: tuple[Road, str] | None = None,
        **kw,
    ) -> Road:
        """Add a road along the pen's pieces (see :class:`Road` for the keyword options).

        ``attach_a`` / ``attach_b`` = (other road, its end) join this road's end A / B to an end of
        an existing road so that their lanes share nodes (lane i meets lane i of the same
        direction); the two ends must coincide geometrically.
        """
        for mine, att in (("A", attach_a), ("B", attach_b)):
            if att is None:
                continue
            other, end = att
            if end == "B":
                arriving, departing = self.node_fwd_end(other), self.node_bwd_start(other)
            else:
                arriving, departing = self.node_bwd_end(other), self.node_fwd_start(other)
            if mine == "A":
                kw.setdefault("fwd_from", arriving)
                kw.setdefault("bwd_to", departing)
            else:
                kw.setdefault("bwd_from", arriving)
                kw.setdefault("fwd_to", departing)
        if name in self.roads:
            raise ValueError(f"{self.name}: duplicate road name {name!r}")
        if any(c in name for c in "<>~.|"):
            raise ValueError(f"road name {name!r} must not contain < > ~ . |")
        road = Road(name, list(pen.pieces), n_fwd, n_bwd, **kw)
        self.roads[name] = road
        for k, p in enumerate(road.pieces):
            for i in range(n_fwd):
                a, b, _ = road.fwd_id(i, k)
                self.net.add_lane(a, b, p.lane(road.off_fwd(i), reverse=False))
        for k in reversed(range(len(road.pieces))):
            for i in range(n_bwd):
                a, b, _ = road.bwd_id(i, k)
                self.net.add_lane(a, b, road.pieces[k].lane(road.off_bwd(i), reverse=True))
        self._road_scenery(road)
        return road

    def continue_road(self, prev: Road, name: str, pen: Pen, n_fwd: int, n_bwd: int, **kw) -> Road:
        """A road that continues ``prev`` past its end B, sharing its end nodes (lane i meets lane i).

        Lanes that exist on only one side of the joint simply start or end there (an added
        acceleration / turn lane, or a lane that leaves along a ramp).
        """
        kw.setdefault("fwd_from", self.node_fwd_end(prev))
        if n_bwd and prev.n_bwd:
            kw.setdefault("bwd_to", self.node_bwd_start(prev))
        return self.road(name, pen, n_fwd, n_bwd, **kw)

    @staticmethod
    def node_fwd_end(road: Road) -> str:
        """Node where the road's forward lanes end (its end B)."""
        return road.fwd_id(0, len(road.pieces) - 1)[1]

    @staticmethod
    def node_fwd_start(road: Road) -> str:
        """Node where the road's forward lanes start (its end A)."""
        return road.fwd_id(0, 0)[0]

    @staticmethod
    def node_bwd_start(road: Road) -> str:
        """Node where the road's backward lanes start (its end B)."""
        return road.bwd_id(0, len(road.pieces) - 1)[0]

    @staticmethod
    def node_bwd_end(road: Road) -> str:
        """Node where the road's backward lanes end (its end A)."""
        return road.bwd_id(0, 0)[1]

    def _road_scenery(self, road: Road) -> None:
        w_half = 0.5 * LANE_WIDTH
        for s0, s1 in road.painted_ranges():
            self.road_surfaces.append(
                Surface("road", ccw(strip(road, road.right_edge, road.left_edge, s0, s1)))
            )
            if road.median > 0:
                self.road_surfaces.append(
                    Surface("median", ccw(strip(road, -road.median / 2, road.median / 2, s0, s1)))
                )
            # markings: lane lines of both directions
            for i in range(road.n_fwd - 1):
                self.markings.append(Marking("broken_white", road.sample(road.off_fwd(i) - w_half, s0, s1)))
            for i in range(road.n_bwd - 1):
                self.markings.append(Marking("broken_white", road.sample(road.off_bwd(i) + w_half, s0, s1)))
            if road.n_fwd:
                self.markings.append(Marking("solid_white", road.sample(road.right_edge + 0.2, s0, s1)))
            if road.n_bwd:
                self.markings.append(Marking("solid_white", road.sample(road.left_edge - 0.2, s0, s1)))
            if road.n_fwd and road.n_bwd:
                if road.median == 0:
                    self.markings.append(Marking("double_yellow", road.sample(0.0, s0, s1), width=0.4))
                else:
                    for off in (-road.median / 2 - 0.25, road.median / 2 + 0.25):
                        self.markings.append(Marking("double_yellow", road.sample(off, s0, s1), width=0.4))
            else:
                self.markings.append(Marking("solid_white", road.sample(-0.2 if road.n_fwd else 0.2, s0, s1)))
            for side, edge in ((-1, road.right_edge), (1, road.left_edge)):
                if road.sidewalk:
                    self.side_surfaces.append(
                        Surface("sidewalk", ccw(strip(road, edge, edge + side * (SIDEWALK + CURB), s0, s1)))
                    )
                    self.curbs.append(Surface("curb", ccw(strip(road, edge, edge + side * CURB, s0, s1))))
                if road.barrier and side in road.barrier_sides:
                    t0, t1 = road.barrier_trim.get(side, (0.0, 0.0))
                    for a, bb in subtract_ranges(max(s0, t0), min(s1, road.length - t1), road.barrier_gaps):
                        self.structures.append(
                            Structure(
                                "barrier", ccw(strip(road, edge + side * 0.4, edge + side * 0.9, a, bb)), 0.9
                            )
                        )
                if road.sidewalk and road.lights:
                    self._lights(road, edge + side * (CURB + 0.5), s0, s1)
            if road.median_barrier and road.median > 0:
                for a, bb in subtract_ranges(s0, s1, road.barrier_gaps):
                    self.structures.append(Structure("barrier", ccw(strip(road, -0.25, 0.25, a, bb)), 0.9))

    def _lights(self, road: Road, off: float, s0: float, s1: float, spacing: float = 30.0) -> None:
        if s1 - s0 < 20:
            return
        n = int((s1 - s0 - 10) // spacing) + 1
        for s in np.linspace(s0 + 5, s1 - 5, n):
            p = road.point(float(s), off)
            self.structures.append(Structure("pole", box(p[0], p[1], 0.3, 0.3, road.heading(float(s))), 6.0))

    def wall(
        self,
        road: Road,
        s0: float,
        s1: float,
        kind: str = "wall",
        height: float = 1.0,
        gap: float = 0.3,
        thickness: float = 0.4,
        sides: tuple[int, ...] = (-1, 1),
    ) -> None:
        """Walls along a road's edges between arc lengths (bridge parapets, tunnel walls)."""
        for side in sides:
            edge = road.right_edge if side < 0 else road.left_edge
            a = edge + side * gap
            self.structures.append(Structure(kind, ccw(strip(road, a, a + side * thickness, s0, s1)), height))

    def ceiling(self, road: Road, s0: float, s1: float, height: float, extra: float = 1.0) -> None:
        """An overhead slab over a road between arc lengths (tunnel roof, overpass deck)."""
        poly = strip(road, road.right_edge - extra, road.left_edge + extra, s0, s1)
        self.ceilings.append(Ceiling(ccw(poly), height))

    # ---- ends and junctions ----------------------------------------------------------------
    def lanes_in(self, road: Road, end: str) -> list[LaneId]:
        """Lanes arriving at the road's end ``"A"`` (start) or ``"B"`` (end), index order."""
        k_last = len(road.pieces) - 1
        if end == "B":
            return [road.fwd_id(i, k_last) for i in range(road.n_fwd)]
        return [road.bwd_id(i, 0) for i in range(road.n_bwd)]

    def lanes_out(self, road: Road, end: str) -> list[LaneId]:
        """Lanes leaving the road's end ``"A"`` or ``"B"``, index order."""
        k_last = len(road.pieces) - 1
        if end == "A":
            return [road.fwd_id(i, 0) for i in range(road.n_fwd)]
        return [road.bwd_id(i, k_last) for i in range(road.n_bwd)]

    def lane(self, lid: LaneId) -> AbstractLane:
        """The lane of an id."""
        return self.net.get_lane(lid)

    # ---- buildings -------------------------------------------------------------------------
    def fill_buildings(
        self,
        region: tuple[float, float, float, float],
        *,
        margin: float = 1.5,
        max_size: float = 40.0,
        min_size: float = 8.0,
        heights: tuple[float, float] = (8.0, 35.0),
        res: float = 1.0,
        density: float = 1.0,
    ) -> None:
        """Fill free ground inside ``region`` (xmin, ymin, xmax, ymax) with rectangular buildings.

        Free means: outside every road, sidewalk, median, water surface, junction and structure,
        with ``margin`` metres to spare. Lots are split quadtree-wise from ``max_size`` down to
        ``min_size`` metres until they fit; heights are drawn uniformly from ``heights`` metres.
        """
        x0, y0, x1, y1 = region
        nx, ny = int(math.ceil((x1 - x0) / res)), int(math.ceil((y1 - y0) / res))
        occ = np.zeros((ny, nx), dtype=bool)
        polys = [
            s.polygon for s in self.road_surfaces + self.side_surfaces + self.ground if s.kind != "grass"
        ]
        polys += [s.polygon for s in self.structures]
        polys += [ch.polygon for ch in self.ceilings]
        for poly in polys:
            rasterize(poly, occ, x0, y0, res)
        # lanes too (junction connectors may cut corners)
        grow = int(math.ceil(margin / res))
        occ = dilate(occ, grow)
        self.structures += place_buildings(
            occ, region, self.rng, res=res, max_size=max_size, min_size=min_size, heights=heights,
            density=density,
        )

    # ---- result ----------------------------------------------------------------------------
    def build(self, domain_label: int | None, description: str) -> Town:
        """The finished town (routes are attached by :func:`town_gym.towns.get_town`)."""
        surfaces = self.ground + self.road_surfaces + self.side_surfaces + self.curbs
        return Town(
            self.name,
            domain_label,
            self.net,
            surfaces,
            self.markings,
            self.structures,
            self.ceilings,
            self.junction_lanes,
            description=description,
        )


def place_buildings(
    occ: np.ndarray,
    region: tuple[float, float, float, float],
    rng: np.random.Generator,
    *,
    res: float = 1.0,
    max_size: float = 40.0,
    min_size: float = 8.0,
    heights: tuple[float, float] = (8.0, 35.0),
    density: float = 1.0,
) -> list[Structure]:
    """Rectangular buildings on the free cells of an occupancy grid (``occ[row = y, col = x]``, True taken).

    The grid covers ``region`` (xmin, ymin, xmax, ymax) at ``res`` metres per cell. Lots of
    ``max_size`` metres are split quadtree-wise (at 40-60 %) down to ``min_size`` metres until
    they are free; a free lot becomes a building (inset 0.5 m) with probability ``density``, its
    height drawn uniformly from ``heights`` metres. Seeded through ``rng``: deterministic.
    """
    x0, y0, x1, y1 = region
    ny, nx = occ.shape
    integral = np.zeros((ny + 1, nx + 1), dtype=np.int64)
    integral[1:, 1:] = np.cumsum(np.cumsum(occ, axis=0), axis=1)
    out: list[Structure] = []

    def free(ax, ay, bx, by):
        i0, j0 = int((ax - x0) / res), int((ay - y0) / res)
        i1, j1 = int(math.ceil((bx - x0) / res)), int(math.ceil((by - y0) / res))
        if i0 < 0 or j0 < 0 or i1 > nx or j1 > ny:
            return False
        return (integral[j1, i1] - integral[j0, i1] - integral[j1, i0] + integral[j0, i0]) == 0

    def place(ax, ay, bx, by):
        w, h = bx - ax, by - ay
        if w < min_size or h < min_size:
            return
        if free(ax, ay, bx, by):
            if rng.random() <= density:
                inset = 0.5
                poly = np.array(
                    [
                        [ax + inset, ay + inset],
                        [bx - inset, ay + inset],
                        [bx - inset, by - inset],
                        [ax + inset, by - inset],
                    ]
                )
                out.append(Structure("building", poly, float(rng.uniform(*heights))))
            return
        if w >= h:
            f = rng.uniform(0.4, 0.6)
            place(ax, ay, ax + w * f, by)
            place(ax + w * f, ay, bx, by)
        else:
            f = rng.uniform(0.4, 0.6)
            place(ax, ay, bx, ay + h * f)
            place(ax, ay + h * f, bx, by)

    for ax in np.arange(x0, x1, max_size):
        for ay in np.arange(y0, y1, max_size):
            place(ax, ay, min(ax + max_size, x1), min(ay + max_size, y1))
    return out
