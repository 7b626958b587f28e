"""Real towns: decks over roads (levels in the lane look-up, ceilings) and the generated scenery."""

from __future__ import annotations

import math

import numpy as np
import pytest

from town_gym.road.lane_monitor import LaneMonitor
from town_gym.road.town import LEVEL_TOLERANCE
from town_gym.towns import get_town
from town_gym.towns.opendrive.carla_towns import STYLES, get_carla_network
from town_gym.towns.opendrive.scenery import generate_scenery, scenery_seed
from town_gym.vehicle.dynamics import EgoState


def _crossing(town):
    """A point under a deck with a lane on each level there: (x, y, lower hit, upper hit)."""
    for c in town.ceilings:
        centre = c.polygon.mean(axis=0)
        for t in (0.2, 0.4, 0.6):  # points between the centre and each vertex
            for v in c.polygon:
                x, y = t * v + (1.0 - t) * centre
                hits = town.locate(float(x), float(y))
                zs = [town.lane_height(lid, s) for lid, s, _ in hits]
                if hits and max(zs) - min(zs) > LEVEL_TOLERANCE:
                    lo, hi = hits[int(np.argmin(zs))], hits[int(np.argmax(zs))]
                    return float(x), float(y), lo, hi
    raise AssertionError(f"{town.name}: no point with lanes on two levels under a deck")


@pytest.mark.parametrize("name", ["CarlaTown04", "CarlaTown05"])
def test_decks_over_roads_are_ceilings_and_the_lane_look_up_keeps_to_the_ego_level(name):
    town = get_town(name)
    assert len(town.ceilings) >= 2 and all(4.0 < c.height < 20.0 for c in town.ceilings)
    x, y, lo, hi = _crossing(town)
    for hit in (lo, hi):
        lane = town.lane(hit[0])
        yaw = float(lane.heading_at(hit[1]))
        mon = LaneMonitor(town)
        state = mon.reset(EgoState(x, y, yaw, 5.0, 4.7, 1.85), hit[0])
        assert state.lane == hit[0] and not state.off_road and not state.wrong_lane, (name, hit)
        assert state.z == pytest.approx(town.lane_height(hit[0], hit[1]))
    # without a level both lanes are under the point: the look-up alone cannot tell them apart
    ids = {lid for lid, _, _ in town.locate(x, y)}
    assert {lo[0], hi[0]} <= ids
    assert lo[0] not in {h[0] for h in town.lanes_near_height(town.locate(x, y), town.lane_height(*hi[:2]))}


def test_driving_off_a_deck_is_off_road_not_the_road_below():
    town = get_town("CarlaTown04")
    x, y, lo, hi = _crossing(town)
    deck = town.lane(hi[0])
    mon = LaneMonitor(town)
    s, _ = deck.local_coordinates(np.array([x, y]))
    yaw = float(deck.heading_at(s))
    mon.reset(EgoState(x, y, yaw, 5.0, 4.7, 1.85), hi[0])
    # step sideways off the deck, far enough to clear the deck's lanes but still above the road below
    for d in np.arange(1.0, 40.0, 1.0):
        px, py = x - d * math.sin(yaw), y + d * math.cos(yaw)
        hits = town.locate(px, py)
        levels = [town.lane_height(lid, s) for lid, s, _ in hits]
        if hits and max(levels) < town.lane_height(*hi[:2]) - LEVEL_TOLERANCE:
            break
    else:
        pytest.fail("no point beside the deck over the road below")
    mon.update(EgoState(px, py, yaw, 5.0, 4.7, 1.85))
    assert mon.state.off_road and mon.state.lane is None
    assert mon.state.z == pytest.approx(town.lane_height(*hi[:2]), abs=0.5)  # it keeps the deck's height
    # the same point seen from the road below is on the road
    below = LaneMonitor(town)
    below.reset(EgoState(x, y, float(town.lane(lo[0]).heading_at(lo[1])), 5.0, 4.7, 1.85), lo[0])
    below.update(EgoState(px, py, float(town.lane(lo[0]).heading_at(lo[1])), 5.0, 4.7, 1.85))
    assert not below.state.off_road


def test_scenery_is_seeded_and_deterministic():
    net = get_carla_network("Town02")
    a = generate_scenery(net, STYLES["Town02"], scenery_seed("CarlaTown02"))
    b = generate_scenery(net, STYLES["Town02"], scenery_seed("CarlaTown02"))
    c = generate_scenery(net, STYLES["Town02"], scenery_seed("other"))
    assert len(a) == len(b) and all(
        x.kind == y.kind and x.height == y.height and np.array_equal(x.polygon, y.polygon)
        for x, y in zip(a, b, strict=True)
    )
    assert [s.height for s in a] != [s.height for s in c]


@pytest.mark.parametrize("name", ["CarlaTown03", "CarlaTown05"])
def test_buildings_stand_back_from_the_roads_and_poles_stand_beside_them(name):
    town = get_town(name)
    style = STYLES[name.removeprefix("Carla")]
    buildings = [s for s in town.structures if s.kind == "building"]
    poles = [s for s in town.structures if s.kind == "pole"]
    assert len(buildings) > 150 and len(poles) > 50
    assert all(style.heights[0] <= b.height <= style.heights[1] for b in buildings)
    net = get_carla_network(name.removeprefix("Carla"))
    sidewalks = [
        np.concatenate([nl.left, nl.right[::-1]]) for nl in net.lanes.values() if nl.type == "sidewalk"
    ]
    for b in buildings[::5]:
        p = b.polygon
        ring = np.concatenate(
            [p + (q - p) * t for t in np.linspace(0.0, 1.0, 5)[:-1] for q in [np.roll(p, -1, axis=0)]]
        )
        for px, py in ring:
            assert not town.locate(float(px), float(py)), (name, "building on a lane", px, py)
    # a sidewalk's middle is never inside a building
    mids = np.concatenate([0.5 * (s[: len(s) // 2] + s[len(s) // 2 :][::-1]) for s in sidewalks[:60]])
    from town_gym.road.collision import StructureIndex

    index = StructureIndex(buildings)
    for px, py in mids[::7]:
        assert not index.overlapping(
            float(px),
            float(py),
            0.0,
            0.2,
            0.2,
            np.array(
                [[px - 0.1, py - 0.1], [px + 0.1, py - 0.1], [px + 0.1, py + 0.1], [px - 0.1, py + 0.1]]
            ),
        ), (name, px, py)
    for pole in poles[::10]:
        cx, cy = pole.polygon.mean(axis=0)
        assert not town.locate(float(cx), float(cy)), (name, "pole on a lane")
