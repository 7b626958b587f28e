"""The OpenDRIVE reader: hand-written snippets with known answers, and CARLA's own parser as reference."""

from __future__ import annotations

import gzip
import math

import numpy as np
import pytest
from highway_env.road.lane import CircularLane, StraightLane

from town_gym.towns import get_town
from town_gym.towns.opendrive.carla_towns import (
    CARLA_TOWNS,
    find_opendrive,
    get_carla_network,
    load_opendrive_town,
)
from town_gym.towns.opendrive.convert import build_opendrive_town, marking_kind
from town_gym.towns.opendrive.geometry import reference_line
from town_gym.towns.opendrive.lanes import SampledLane
from town_gym.towns.opendrive.network import _bridge, build_network, missing_topology_edges
from town_gym.towns.opendrive.parser import OpenDriveError, parse_opendrive


def _lane(lid, typ="driving", a=3.5, b=0.0, mark="broken", color="white", pred=None, succ=None):
    link = ""
    if pred is not None or succ is not None:
        link = "<link>" + (f'<predecessor id="{pred}"/>' if pred is not None else "")
        link += (f'<successor id="{succ}"/>' if succ is not None else "") + "</link>"
    return (
        f'<lane id="{lid}" type="{typ}">{link}<width sOffset="0" a="{a}" b="{b}" c="0" d="0"/>'
        f'<roadMark sOffset="0" type="{mark}" color="{color}" width="0.125"/></lane>'
    )


def _road(rid, geometry, length, lanes_right, lanes_left="", junction="-1", link="", offset=0.0):
    return (
        f'<road id="{rid}" length="{length}" junction="{junction}"><link>{link}</link>'
        f"<planView>{geometry}</planView>"
        f'<lanes><laneOffset s="0" a="{offset}" b="0" c="0" d="0"/><laneSection s="0">'
        + (f"<left>{lanes_left}</left>" if lanes_left else "")
        + '<center><lane id="0" type="none"><roadMark sOffset="0" type="solid solid" color="yellow"'
        ' width="0.125"/></lane></center>'
        + f"<right>{lanes_right}</right></laneSection></lanes></road>"
    )


def _xodr(*parts):
    head = '<?xml version="1.0"?><OpenDRIVE><header revMajor="1" revMinor="4"/>'
    return head + "".join(parts) + "</OpenDRIVE>"


LINE = '<geometry s="0" x="0" y="0" hdg="0" length="20"><line/></geometry>'
# a left quarter circle of radius 20 m starting at (20, 0) heading east
ARC = f'<geometry s="0" x="20" y="0" hdg="0" length="{10 * math.pi}"><arc curvature="0.05"/></geometry>'


def _two_roads():
    """Road 1 (straight, 20 m, one lane each way) -> road 2 (quarter circle), road-to-road links."""
    r1 = _road(
        "1", LINE, 20, _lane(-1, succ=-1), _lane(1, pred=1),
        link='<successor elementType="road" elementId="2" contactPoint="start"/>',
    )
    r2 = _road(
        "2", ARC, 10 * math.pi, _lane(-1, pred=-1), _lane(1, succ=1),
        link='<predecessor elementType="road" elementId="1" contactPoint="end"/>',
    )
    return _xodr(r1, r2)


_G0 = '<geometry s="0" x="0" y="0" hdg="0" length="5">'

# ---- parser -------------------------------------------------------------------------------


def test_parser_reads_roads_lanes_marks_and_links():
    od = parse_opendrive(_two_roads(), source="two.xodr")
    r1, r2 = od.roads["1"], od.roads["2"]
    assert r1.geometries[0].kind == "line" and r2.geometries[0].kind == "arc"
    assert r2.geometries[0].curvature == pytest.approx(0.05)
    sec = r1.sections[0]
    assert [ln.id for ln in sec.left] == [1] and [ln.id for ln in sec.right] == [-1]
    assert sec.right[0].widths[0].a == 3.5 and sec.right[0].successor == -1
    assert sec.center.road_marks[0].type == "solid solid" and sec.center.road_marks[0].color == "yellow"
    assert r1.successor.element_id == "2" and r1.successor.contact_point == "start"


@pytest.mark.parametrize(
    "text, words",
    [
        (_xodr(_road("7", _G0 + '<spiral curvStart="0" curvEnd="0.1"/></geometry>', 5, _lane(-1))),
         ["bad.xodr", "road 7", "spiral", "not supported"]),
        (_xodr(_road("8", _G0 + "<paramPoly3/></geometry>", 5, _lane(-1))), ["road 8", "paramPoly3"]),
        (_xodr(_road("9", '<geometry s="0" x="0" hdg="0" length="5"><line/></geometry>', 5, _lane(-1))),
         ["road 9", "lacks the attribute 'y'"]),
        (_xodr(_road("3", LINE, 20, _lane(-1).replace('a="3.5"', 'a="wide"'))), ["road 3", "not a number"]),
        (_xodr(*[_road("4", LINE, 20, _lane(-1))] * 2), ["road 4", "duplicate road id"]),
        ("<svg></svg>", ["bad.xodr", "not an OpenDRIVE file"]),
        ("<OpenDRIVE><road", ["bad.xodr", "not an XML document"]),
    ],
)
def test_bad_input_is_one_line_naming_file_and_road(text, words):
    with pytest.raises(OpenDriveError) as err:
        build_network(parse_opendrive(text, source="bad.xodr"))
    msg = str(err.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg


@pytest.mark.parametrize(
    "link, words",
    [
        ('<successor elementType="road" elementId="99" contactPoint="start"/>', ["road 1", "road 99"]),
        ('<successor elementType="junction" elementId="5"/>', ["road 1", "junction 5"]),
    ],
)
def test_broken_road_link_is_an_error(link, words):
    text = _xodr(_road("1", LINE, 20, _lane(-1, succ=-1), link=link))
    with pytest.raises(OpenDriveError, match="does not exist") as err:
        build_network(parse_opendrive(text, source="broken.xodr"))
    for w in words:
        assert w in str(err.value)


def test_broken_lane_link_is_an_error():
    text = _two_roads().replace('<successor id="-1"/>', '<successor id="-3"/>', 1)
    with pytest.raises(OpenDriveError, match=r"road 1: lane -1 at its end links to lane -3 of road 2"):
        build_network(parse_opendrive(text, source="broken.xodr"))


# ---- geometry -----------------------------------------------------------------------------


def test_reference_line_of_line_and_arc():
    od = parse_opendrive(_two_roads())
    x, y, h, k = reference_line(od.roads["1"].geometries, np.array([0.0, 7.5, 20.0]))
    np.testing.assert_allclose(np.column_stack([x, y]), [[0, 0], [7.5, 0], [20, 0]], atol=1e-12)
    x, y, h, k = reference_line(od.roads["2"].geometries, np.array([0.0, 5 * math.pi, 10 * math.pi]))
    # centre (20, 20), radius 20: start (20, 0), 45 deg, end (40, 20) heading north
    c = 20.0 * math.sqrt(0.5)
    np.testing.assert_allclose(np.column_stack([x, y]), [[20, 0], [20 + c, 20 - c], [40, 20]], atol=1e-9)
    np.testing.assert_allclose(h, [0, math.pi / 4, math.pi / 2], atol=1e-12)


def test_constant_lanes_are_highway_env_lines_and_arcs_with_left_positive_lateral():
    net = build_network(parse_opendrive(_two_roads()))
    fwd, back = net.lane_of("1", 0, -1).lane, net.lane_of("1", 0, 1).lane
    assert type(fwd) is StraightLane and type(back) is StraightLane
    np.testing.assert_allclose(fwd.position(0, 0), [0, -1.75])
    np.testing.assert_allclose(back.position(0, 0), [20, 1.75])  # left lanes run against s
    assert back.heading_at(0) == pytest.approx(math.pi)
    assert fwd.local_coordinates(np.array([5.0, -1.0]))[1] == pytest.approx(0.75)  # left of travel: +
    arc_fwd, arc_back = net.lane_of("2", 0, -1).lane, net.lane_of("2", 0, 1).lane
    assert type(arc_fwd) is CircularLane and type(arc_back) is CircularLane
    assert arc_fwd.radius == pytest.approx(21.75) and arc_back.radius == pytest.approx(18.25)
    np.testing.assert_allclose(arc_fwd.position(arc_fwd.length, 0), [41.75, 20], atol=1e-9)
    np.testing.assert_allclose(arc_back.position(0, 0), [38.25, 20], atol=1e-9)
    assert arc_fwd.local_coordinates(np.array([41.0, 20.0]))[1] == pytest.approx(0.75)  # towards the centre


def test_tapering_lane_is_a_sampled_lane_with_exact_width_and_edges():
    # lane -1 widens from 3.0 to 5.0 m over 20 m, beside a 2 m lane offset to the left
    text = _xodr(_road("1", LINE, 20, _lane(-1, a=3.0, b=0.1) + _lane(-2, typ="sidewalk", a=2.0), offset=2.0))
    net = build_network(parse_opendrive(text))
    lane = net.lane_of("1", 0, -1).lane
    assert isinstance(lane, SampledLane)
    assert lane.length == pytest.approx(math.hypot(20.0, 1.0), rel=1e-9)  # the centre line drifts 1 m
    for s_ref in (0.0, 7.3, 20.0):
        s = net.lane_of("1", 0, -1).lane_s(s_ref)
        w = 3.0 + 0.1 * s_ref
        assert lane.width_at(s) == pytest.approx(w, abs=1e-9)
        np.testing.assert_allclose(lane.position(s, 0.0), [s_ref, 2.0 - w / 2], atol=1e-9)
        p = lane.position(s, 0.4)
        s2, lat2 = lane.local_coordinates(p)
        assert s2 == pytest.approx(s, abs=1e-6) and lat2 == pytest.approx(0.4, abs=1e-6)
    side = net.lane_of("1", 0, -2)
    assert side.type == "sidewalk" and side.lane_id is None  # kept, but not in the drivable graph
    np.testing.assert_allclose(side.left[-1], [20, -3.0], atol=1e-9)
    np.testing.assert_allclose(side.right[-1], [20, -5.0], atol=1e-9)


# ---- network and town -----------------------------------------------------------------------


def _junction_map():
    """Road 1 -> junction 100 (connecting road 10, a left quarter turn) -> road 2 heading north."""
    r1 = _road("1", LINE, 20, _lane(-1), _lane(1), link='<successor elementType="junction" elementId="100"/>')
    r10 = _road(
        "10", ARC, 10 * math.pi, _lane(-1, mark="none", pred=-1, succ=-1), junction="100",
        link='<predecessor elementType="road" elementId="1" contactPoint="end"/>'
             '<successor elementType="road" elementId="2" contactPoint="start"/>',
    )
    g2 = '<geometry s="0" x="40" y="20" hdg="1.5707963267948966" length="30"><line/></geometry>'
    r2 = _road("2", g2, 30, _lane(-1), _lane(1), link='<predecessor elementType="junction" elementId="100"/>')
    junction = (
        '<junction id="100" name="j"><connection id="0" incomingRoad="1" connectingRoad="10" '
        'contactPoint="start"><laneLink from="-1" to="-1"/></connection></junction>'
    )
    return _xodr(r1, r10, r2, junction)


def test_successors_through_junctions_share_nodes():
    net = build_network(parse_opendrive(_junction_map()))
    a, c, b = net.lane_of("1", 0, -1), net.lane_of("10", 0, -1), net.lane_of("2", 0, -1)
    assert a.successors == (c.key,) and c.successors == (b.key,) and b.predecessors == (c.key,)
    assert a.lane_id[1] == c.lane_id[0] and c.lane_id[1] == b.lane_id[0]
    assert net.lane_of("2", 0, 1).successors == ()  # no connection for the other direction
    town = build_opendrive_town(net, "Snippet")
    assert town.successors(a.lane_id) == [c.lane_id] and town.successors(c.lane_id) == [b.lane_id]
    assert town.junction_lanes == frozenset({c.lane_id})


@pytest.mark.parametrize("name", CARLA_TOWNS)
def test_successors_are_every_opendrive_link(name):
    """``Town.successors`` returns each lane the file links a lane to, joins with a jump included."""
    net = get_carla_network(name)
    town = get_town(f"Carla{name}")
    n = 0
    for nl in net.lanes.values():
        if nl.lane_id is None:
            continue
        linked = [net.lanes[q].lane_id for q in nl.successors if q in net.lanes and net.lanes[q].lane_id]
        assert town.successors(nl.lane_id) == linked, nl.key
        n += len(linked)
    assert n > 200


TOWN06_JUMPS = (  # linked lanes whose centre lines are 0.5 m apart at the join
    (("505", 1, 3), ("505", 0, 3)), (("379", 1, 3), ("379", 0, 6)), (("701", 0, -3), ("701", 1, -3)),
)


def test_town06_joins_with_a_lateral_jump_are_successors():
    net, town = get_carla_network("Town06"), get_town("CarlaTown06")
    for a, b in TOWN06_JUMPS:
        la, lb = net.lanes[a].lane_id, net.lanes[b].lane_id
        end, start = town.lane(la).position(town.lane(la).length, 0.0), town.lane(lb).position(0.0, 0.0)
        assert float(np.hypot(*(end - start))) == pytest.approx(0.5, abs=0.01)  # not a geometric join
        assert lb in town.successors(la)


def _along(lane, s, d):
    """The centre-line point at ``s`` moved ``d`` metres along the lane's heading there."""
    h = lane.heading_at(s)
    return lane.position(s, 0.0) + d * np.array([math.cos(h), math.sin(h)])


@pytest.mark.parametrize("name", ["CarlaTown03", "CarlaTown06", "Town05"])
def test_lane_ends_locate_in_their_lane(name):
    """A lane's first and last points moved 0.5 mm out along its heading locate in it; 1 cm out, not."""
    town = get_town(name)
    for lid in town.lane_ids:
        lane = town.lane(lid)
        for s, d in ((0.0, -5e-4), (lane.length, 5e-4)):
            hits = {h[0]: h[1] for h in town.locate(*map(float, _along(lane, s, d)))}
            assert lid in hits, (lid, s)
            assert hits[lid] == pytest.approx(s, abs=1e-9)  # s is clamped to the lane
        assert lid not in town.lanes_at(*map(float, _along(lane, 0.0, -0.01)))


def test_town_lookup_follows_a_varying_width():
    text = _xodr(_road("1", LINE, 20, _lane(-1, a=3.0, b=0.1)))
    town = build_opendrive_town(build_network(parse_opendrive(text)), "Taper")
    # at x = 2 the lane spans y in [-3.2, 0]; at x = 18 [-4.8, 0]
    assert town.lanes_at(2.0, -3.0) and not town.lanes_at(2.0, -3.4)
    assert town.lanes_at(18.0, -4.6) and not town.lanes_at(18.0, -5.0)
    (lid, s, lat), = town.locate(18.0, -0.5)
    # centre at y = -2.4, the centre line slopes by 0.05: lat is measured across it
    assert lat == pytest.approx(1.9 / math.hypot(1.0, 0.05), abs=1e-6)


def test_town_locate_agrees_with_the_lane_on_a_sharp_sampled_bend():
    # a tapering lane on a left quarter circle of radius 8 m: a SampledLane whose 0.5 m chords
    # overlap on the inner side of the bend
    arc = f'<geometry s="0" x="0" y="0" hdg="0" length="{4 * math.pi}"><arc curvature="0.125"/></geometry>'
    text = _xodr(_road("1", arc, 4 * math.pi, "", _lane(1, a=3.0, b=0.05)))
    town = build_opendrive_town(build_network(parse_opendrive(text)), "Bend")
    (lid,) = town.lane_ids
    lane = town.lane(lid)
    assert isinstance(lane, SampledLane)
    for s in np.linspace(0.3, lane.length - 0.3, 37):
        for frac in (-0.45, 0.0, 0.45):
            p = lane.position(s, frac * lane.width_at(s))
            hits = {h[0]: h[1:] for h in town.locate(*p)}
            np.testing.assert_allclose(hits[lid], lane.local_coordinates(p), atol=1e-9)


def test_town_has_surfaces_and_markings_by_type_and_colour():
    text = _xodr(_road("1", LINE, 20, _lane(-1, mark="solid") + _lane(-2, typ="sidewalk", mark="none"),
                       _lane(1, mark="broken")))
    town = build_opendrive_town(build_network(parse_opendrive(text)), "Marks")
    kinds = sorted(m.kind for m in town.markings)
    assert kinds == ["broken_white", "double_yellow", "solid_white"]
    assert [s.kind for s in town.surfaces] == ["sidewalk", "road", "road"]  # graph lanes painted last
    assert marking_kind("curb", "standard") is None and marking_kind("none", "white") is None


@pytest.mark.parametrize(
    "mark_type, color, lane_id, kind",
    [
        ("broken", "yellow", 0, "broken_yellow"),  # Town01's and Town02's centre lines
        ("solid", "yellow", -1, "solid_yellow"),
        ("solid solid", "yellow", 0, "double_yellow"),
        ("solid broken", "yellow", 0, "solid_broken_yellow"),  # centre lane: listed left to right
        ("solid broken", "yellow", -1, "solid_broken_yellow"),  # right lane: inside (left) first
        ("solid broken", "yellow", 2, "broken_solid_yellow"),  # left lane: inside is on the right
        ("broken solid", "yellow", 0, "broken_solid_yellow"),
        ("solid", "standard", 1, "solid_white"),
        ("solid solid", "white", 0, "solid_white"),
        ("broken broken", "yellow", 0, "broken_yellow"),
        ("solid solid solid", "white", 0, None),
    ],
)
def test_marking_kind_keeps_colour_and_the_side_of_each_line(mark_type, color, lane_id, kind):
    assert marking_kind(mark_type, color, lane_id) == kind


def test_degenerate_sections_are_bridged():
    edges = {(("1", 0, -1), ("1", 1, -1)), (("1", 1, -1), ("1", 2, -1))}
    assert _bridge(edges, {("1", 1, -1)}) == {(("1", 0, -1), ("1", 2, -1))}


def test_conversion_is_cached_on_disk(tmp_path):
    path = tmp_path / "two.xodr.gz"
    path.write_bytes(gzip.compress(_two_roads().encode()))
    net1, town1 = load_opendrive_town(path, "Two", directory=tmp_path / "cache")
    files = list((tmp_path / "cache").glob("Two-*.npz"))
    assert len(files) == 1
    net2, town2 = load_opendrive_town(path, "Two", directory=tmp_path / "cache")
    assert town2 is not town1 and town2.lane_ids == town1.lane_ids
    files[0].write_bytes(b"damaged")
    net3, town3 = load_opendrive_town(path, "Two", directory=tmp_path / "cache")
    assert town3.lane_ids == town1.lane_ids and files[0].read_bytes() != b"damaged"


# ---- against CARLA's parser (carla.Map, no server) ---------------------------------------------

WAYPOINT_SPACING = 3.0  # metres


@pytest.fixture(scope="module")
def carla():
    return pytest.importorskip("carla")


@pytest.mark.parametrize("name", CARLA_TOWNS)
def test_lanes_match_carla(carla, name):
    net = get_carla_network(name)
    ref = carla.Map(name, gzip.open(find_opendrive(name), "rt").read())
    town = get_town(f"Carla{name}")
    pos_err, width_err, z_err, mark_bad, unlocated, n = 0.0, 0.0, 0.0, [], [], 0
    for w in ref.generate_waypoints(WAYPOINT_SPACING):
        if (str(w.road_id), w.section_id) in net.degenerate_sections:
            continue  # shorter than a micrometre: no lane here
        nl = net.lane_of(w.road_id, w.section_id, w.lane_id)
        s = nl.lane_s(w.s)
        loc = w.transform.location
        if nl.lane_id is not None and nl.lane_id not in town.lanes_at(loc.x, -loc.y):
            unlocated.append((nl.key, round(w.s, 3)))  # CARLA's waypoints at s = 0 of a lane included
        p = nl.lane.position(s, 0.0)
        pos_err = max(pos_err, math.hypot(p[0] - loc.x, p[1] + loc.y))  # CARLA (UE4) y = -OpenDRIVE y
        width_err = max(width_err, abs(nl.lane.width_at(s) - w.lane_width))
        z_err = max(z_err, abs(nl.height_at(s) - loc.z))
        # CARLA's right marking of a lane is its own outer mark, the left one its inner neighbour's
        for ours, theirs in ((nl.mark_at(w.s), w.right_lane_marking), (net.inner_mark_at(nl.key, w.s),
                                                                      w.left_lane_marking)):
            bad = _mark_mismatch(ours, theirs)
            if bad:
                mark_bad.append((nl.key, round(w.s, 3), bad))
        n += 1
    assert n > 900
    assert pos_err < 0.05 and width_err < 0.02 and z_err < 0.05
    assert not mark_bad, mark_bad[:5]
    assert not unlocated, unlocated[:5]


_CARLA_MARK = {
    "none": "NONE",
    "solid": "Solid",
    "broken": "Broken",
    "solid solid": "SolidSolid",
    "solid broken": "SolidBroken",
    "broken solid": "BrokenSolid",
    "curb": "Curb",
}


def _mark_mismatch(mark, carla_mark):
    """A description of how our road mark differs from CARLA's lane marking, or None."""
    if mark is None:
        return None
    typ = str(carla_mark.type)
    if _CARLA_MARK.get(mark.type, "Other") != typ:
        return f"type {mark.type!r} vs {typ}"
    if mark.type in ("solid", "broken") and mark.color.capitalize() != str(carla_mark.color):
        return f"colour {mark.color!r} vs {carla_mark.color}"
    return None


@pytest.mark.parametrize("name", CARLA_TOWNS)
def test_every_carla_topology_edge_is_a_successor(carla, name):
    net = get_carla_network(name)
    ref = carla.Map(name, gzip.open(find_opendrive(name), "rt").read())
    theirs, missing = missing_topology_edges(net, ref.get_topology())
    assert len(theirs) > 200
    assert not missing, sorted(missing)[:5]
