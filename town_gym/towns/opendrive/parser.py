"""OpenDRIVE (1.4) XML -> typed frozen dataclasses, for the parts CARLA's town files use.

Read: roads (length, junction id, road links), the plan view (``line`` and ``arc`` geometry), the
elevation profile, lane offsets, lane sections with their left / centre / right lanes (type,
cubic width polynomials, road marks, lane links) and junctions with their connections and lane
links. Not read (absent from the CARLA files): objects, signals, superelevation / lateral
profiles, lane heights, road types and speeds.

Anything this reader cannot represent faithfully is an error, never a silent approximation: a
geometry type other than ``line`` / ``arc`` (``spiral``, ``poly3``, ``paramPoly3``), a missing or
malformed attribute, a file that is not OpenDRIVE. Every message is one line naming the file and
the road (or junction) it concerns, e.g. ``Town03.xodr: road 17: plan-view geometry 'spiral' is
not supported (only line and arc)``.

>>> od = parse_opendrive(_SNIPPET, source="snippet.xodr")
>>> od.roads["1"].geometries[0].kind, od.roads["1"].sections[0].right[0].widths[0].a
('line', 3.5)
"""

from __future__ import annotations

import gzip
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

SUPPORTED_GEOMETRY = ("line", "arc")


class OpenDriveError(ValueError):
    """Bad or unsupported OpenDRIVE input; the message names the file and the road."""


@dataclass(frozen=True)
class Poly3:
    """A cubic ``a + b ds + c ds^2 + d ds^3`` starting at ``s`` (``ds = s' - s``), metres.

    Attributes:
        s: start of the record, metres (road s for lane offsets and elevation; offset from the
            lane section's start for lane widths, as OpenDRIVE's ``sOffset``).
        a, b, c, d: coefficients (a in metres, b dimensionless, c in 1/m, d in 1/m^2).
    """

    s: float
    a: float
    b: float
    c: float
    d: float

    def value(self, s: float) -> float:
        """The polynomial at ``s`` (same frame as :attr:`s`), metres."""
        ds = s - self.s
        return self.a + ds * (self.b + ds * (self.c + ds * self.d))

    def slope(self, s: float) -> float:
        """Its derivative at ``s``, metres per metre."""
        ds = s - self.s
        return self.b + ds * (2.0 * self.c + 3.0 * ds * self.d)


@dataclass(frozen=True)
class Geometry:
    """One plan-view record.

    Attributes:
        s: start on the reference line, metres.
        x, y: start point, metres (OpenDRIVE's inertial frame: x east, y north).
        hdg: start heading, radians counter-clockwise from +x.
        length: length, metres.
        kind: ``"line"`` or ``"arc"``.
        curvature: 1/m, positive turning left (0 for a line).
    """

    s: float
    x: float
    y: float
    hdg: float
    length: float
    kind: str
    curvature: float = 0.0


@dataclass(frozen=True)
class RoadMark:
    """A road mark record on a lane's outer edge (the centre lane: on the lane-offset line).

    Attributes:
        s_offset: start, metres from the lane section's start.
        type: ``"none"``, ``"solid"``, ``"broken"``, ``"solid solid"``, ``"solid broken"``,
            ``"broken solid"``, ``"curb"``, ...
        color: ``"white"``, ``"yellow"``, ... (``"standard"`` when absent).
        width: line width, metres (0 when absent).
        lane_change: ``"none"``, ``"increase"``, ``"decrease"``, ``"both"`` (``"both"`` when absent).
    """

    s_offset: float
    type: str
    color: str
    width: float
    lane_change: str


@dataclass(frozen=True)
class Lane:
    """A lane of a lane section.

    Attributes:
        id: OpenDRIVE lane id: negative on the right of the reference line (travel along s),
            positive on the left (travel against s), 0 the centre lane.
        type: ``"driving"``, ``"sidewalk"``, ``"shoulder"``, ``"parking"``, ``"median"``,
            ``"border"``, ``"bidirectional"``, ``"none"``, ...
        widths: width polynomials (``s`` is the offset from the section's start), empty for lane 0.
        road_marks: road marks, sorted by ``s_offset``.
        predecessor: lane id in the previous section / road, or None.
        successor: lane id in the next section / road, or None.
        level: OpenDRIVE's ``level`` flag (keep the lane flat under superelevation).
    """

    id: int
    type: str
    widths: tuple[Poly3, ...]
    road_marks: tuple[RoadMark, ...]
    predecessor: int | None
    successor: int | None
    level: bool = False


@dataclass(frozen=True)
class LaneSection:
    """A lane section: lanes left (ids 1, 2, ... outwards), centre (id 0), right (ids -1, -2, ...).

    Attributes:
        s: start on the reference line, metres.
        left: left lanes ordered by id 1, 2, ... (innermost first).
        center: the centre lane (id 0): carries the road mark on the lane-offset line.
        right: right lanes ordered by id -1, -2, ... (innermost first).
    """

    s: float
    left: tuple[Lane, ...]
    center: Lane
    right: tuple[Lane, ...]

    def lanes(self) -> tuple[Lane, ...]:
        """Left, centre and right lanes."""
        return self.left + (self.center,) + self.right


@dataclass(frozen=True)
class RoadLink:
    """A road's predecessor or successor.

    Attributes:
        element_type: ``"road"`` or ``"junction"``.
        element_id: the linked road's or junction's id.
        contact_point: ``"start"`` or ``"end"`` of the linked road; None for a junction.
    """

    element_type: str
    element_id: str
    contact_point: str | None


@dataclass(frozen=True)
class Road:
    """A road.

    Attributes:
        id: road id.
        name: road name.
        length: reference-line length, metres.
        junction: id of the junction the road belongs to (a connecting road), ``"-1"`` if none.
        predecessor, successor: the road links, or None.
        geometries: plan-view records, sorted by s.
        elevation: elevation polynomials (road s), metres above the datum.
        lane_offsets: lateral shift of the centre lane from the reference line (road s), metres.
        sections: lane sections, sorted by s.
    """

    id: str
    name: str
    length: float
    junction: str
    predecessor: RoadLink | None
    successor: RoadLink | None
    geometries: tuple[Geometry, ...]
    elevation: tuple[Poly3, ...]
    lane_offsets: tuple[Poly3, ...]
    sections: tuple[LaneSection, ...]

    @property
    def in_junction(self) -> bool:
        """Whether this is a junction's connecting road."""
        return self.junction != "-1"

    def section_end(self, k: int) -> float:
        """End of lane section ``k`` on the reference line, metres."""
        return self.sections[k + 1].s if k + 1 < len(self.sections) else self.length


@dataclass(frozen=True)
class Connection:
    """A junction connection: an incoming road's lanes into a connecting road.

    Attributes:
        id: connection id.
        incoming_road: id of the road entering the junction.
        connecting_road: id of the junction's road that continues it.
        contact_point: the end of the connecting road that touches the incoming road
            (``"start"`` or ``"end"``).
        lane_links: ``(incoming lane id, connecting lane id)`` pairs.
    """

    id: str
    incoming_road: str
    connecting_road: str
    contact_point: str
    lane_links: tuple[tuple[int, int], ...]


@dataclass(frozen=True)
class Junction:
    """A junction: its id, name and connections."""

    id: str
    name: str
    connections: tuple[Connection, ...]


@dataclass(frozen=True)
class OpenDrive:
    """A parsed OpenDRIVE file.

    Attributes:
        source: the file name used in error messages.
        revision: ``(revMajor, revMinor)`` of the header.
        vendor: the header's vendor string.
        roads: by road id, in file order.
        junctions: by junction id, in file order.
    """

    source: str
    revision: tuple[int, int]
    vendor: str
    roads: dict[str, Road]
    junctions: dict[str, Junction]


# --------------------------------------------------------------------------------------------
# Reading


def _by_id(r: _Reader, root: ET.Element, tag: str, read: Callable[[ET.Element], Any]) -> dict[str, Any]:
    """Read every ``<tag>`` child of ``root`` into a dict by its id; a repeated id is an error."""
    out: dict[str, Any] = {}
    for el in root.findall(tag):
        item = read(el)
        if item.id in out:
            raise r.fail(f"{tag} {item.id}", f"duplicate {tag} id")
        out[item.id] = item
    return out


class _Reader:
    """Attribute access with errors that name the file and the element."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, where: str, what: str) -> OpenDriveError:
        return OpenDriveError(f"{self.source}: {where}: {what}")

    def attr(self, el: ET.Element, name: str, where: str) -> str:
        v = el.get(name)
        if v is None:
            raise self.fail(where, f"<{el.tag}> lacks the attribute {name!r}")
        return v

    def num(self, el: ET.Element, name: str, where: str, default: float | None = None) -> float:
        v = el.get(name)
        if v is None:
            if default is not None:
                return default
            raise self.fail(where, f"<{el.tag}> lacks the attribute {name!r}")
        try:
            return float(v)
        except ValueError:
            raise self.fail(where, f"<{el.tag}> attribute {name}={v!r} is not a number") from None

    def int_(self, el: ET.Element, name: str, where: str) -> int:
        v = self.attr(el, name, where)
        try:
            return int(v)
        except ValueError:
            raise self.fail(where, f"<{el.tag}> attribute {name}={v!r} is not an integer") from None

    def poly(self, el: ET.Element, s_name: str, where: str) -> Poly3:
        return Poly3(*(self.num(el, k, where) for k in (s_name, "a", "b", "c", "d")))

    # ---- elements ---------------------------------------------------------------------------
    def road(self, el: ET.Element) -> Road:
        rid = el.get("id")
        if rid is None:
            raise self.fail("road", "<road> lacks the attribute 'id'")
        where = f"road {rid}"
        length = self.num(el, "length", where)
        link = el.find("link")
        pred = self.road_link(link.find("predecessor"), where) if link is not None else None
        succ = self.road_link(link.find("successor"), where) if link is not None else None
        plan = el.find("planView")
        if plan is None:
            raise self.fail(where, "no <planView>")
        geos = tuple(sorted((self.geometry(g, where) for g in plan.findall("geometry")), key=lambda g: g.s))
        if not geos:
            raise self.fail(where, "the plan view has no <geometry>")
        prof = el.find("elevationProfile")
        elev = tuple(self.poly(e, "s", where) for e in prof.findall("elevation")) if prof is not None else ()
        lanes = el.find("lanes")
        if lanes is None:
            raise self.fail(where, "no <lanes>")
        offsets = tuple(self.poly(e, "s", where) for e in lanes.findall("laneOffset"))
        sections = tuple(
            sorted((self.section(s, where) for s in lanes.findall("laneSection")), key=lambda x: x.s)
        )
        if not sections:
            raise self.fail(where, "no <laneSection>")
        return Road(
            id=rid,
            name=el.get("name", ""),
            length=length,
            junction=el.get("junction", "-1"),
            predecessor=pred,
            successor=succ,
            geometries=geos,
            elevation=tuple(sorted(elev, key=lambda p: p.s)),
            lane_offsets=tuple(sorted(offsets, key=lambda p: p.s)),
            sections=sections,
        )

    def road_link(self, el: ET.Element | None, where: str) -> RoadLink | None:
        if el is None:
            return None
        kind = self.attr(el, "elementType", where)
        if kind not in ("road", "junction"):
            raise self.fail(where, f"link elementType {kind!r} is not 'road' or 'junction'")
        cp = el.get("contactPoint")
        if kind == "road" and cp not in ("start", "end"):
            raise self.fail(where, f"road link to {el.get('elementId')!r} has contactPoint {cp!r}")
        return RoadLink(kind, self.attr(el, "elementId", where), cp if kind == "road" else None)

    def geometry(self, el: ET.Element, where: str) -> Geometry:
        s, x, y, hdg, length = (self.num(el, k, where) for k in ("s", "x", "y", "hdg", "length"))
        kids = list(el)
        if len(kids) != 1:
            raise self.fail(where, f"plan-view geometry at s={s:.3f} must hold exactly one shape element")
        kind = kids[0].tag
        if kind == "line":
            return Geometry(s, x, y, hdg, length, "line")
        if kind == "arc":
            return Geometry(s, x, y, hdg, length, "arc", self.num(kids[0], "curvature", where))
        raise self.fail(
            where, f"plan-view geometry {kind!r} at s={s:.3f} is not supported (only line and arc)"
        )

    def section(self, el: ET.Element, where: str) -> LaneSection:
        s = self.num(el, "s", where)
        w = f"{where} lane section s={s:.3f}"
        left = el.find("left")
        right = el.find("right")
        center = el.find("center")
        if center is None or center.find("lane") is None:
            raise self.fail(w, "no centre lane")
        lefts = tuple(sorted((self.lane(x, w) for x in left.findall("lane")), key=lambda ln: ln.id)) if (
            left is not None
        ) else ()
        rights = tuple(sorted((self.lane(x, w) for x in right.findall("lane")), key=lambda ln: -ln.id)) if (
            right is not None
        ) else ()
        if [ln.id for ln in lefts] != list(range(1, len(lefts) + 1)):
            raise self.fail(w, f"left lane ids {[ln.id for ln in lefts]} are not 1, 2, ...")
        if [ln.id for ln in rights] != list(range(-1, -len(rights) - 1, -1)):
            raise self.fail(w, f"right lane ids {[ln.id for ln in rights]} are not -1, -2, ...")
        for ln in lefts + rights:
            if not ln.widths:
                raise self.fail(w, f"lane {ln.id} has no <width>")
        return LaneSection(s, lefts, self.lane(center.find("lane"), w), rights)

    def lane(self, el: ET.Element, where: str) -> Lane:
        lid = self.int_(el, "id", where)
        w = f"{where} lane {lid}"
        widths = tuple(sorted((self.poly(x, "sOffset", w) for x in el.findall("width")), key=lambda p: p.s))
        if el.find("border") is not None:
            raise self.fail(w, "lane <border> records are not supported (only <width>)")
        marks = tuple(
            sorted(
                (
                    RoadMark(
                        s_offset=self.num(m, "sOffset", w),
                        type=m.get("type", "none"),
                        color=m.get("color", "standard"),
                        width=self.num(m, "width", w, default=0.0),
                        lane_change=m.get("laneChange", "both"),
                    )
                    for m in el.findall("roadMark")
                ),
                key=lambda m: m.s_offset,
            )
        )
        link = el.find("link")
        pred = succ = None
        if link is not None:
            p, q = link.find("predecessor"), link.find("successor")
            pred = self.int_(p, "id", w) if p is not None else None
            succ = self.int_(q, "id", w) if q is not None else None
        return Lane(lid, el.get("type", "none"), widths, marks, pred, succ, el.get("level") == "true")

    def junction(self, el: ET.Element) -> Junction:
        jid = self.attr(el, "id", "junction")
        where = f"junction {jid}"
        conns = []
        for c in el.findall("connection"):
            cp = self.attr(c, "contactPoint", where)
            if cp not in ("start", "end"):
                raise self.fail(where, f"connection contactPoint {cp!r} is not 'start' or 'end'")
            links = tuple(
                (self.int_(x, "from", where), self.int_(x, "to", where)) for x in c.findall("laneLink")
            )
            conns.append(
                Connection(
                    id=self.attr(c, "id", where),
                    incoming_road=self.attr(c, "incomingRoad", where),
                    connecting_road=self.attr(c, "connectingRoad", where),
                    contact_point=cp,
                    lane_links=links,
                )
            )
        return Junction(jid, el.get("name", ""), tuple(conns))


def parse_opendrive(text: str, source: str = "<string>") -> OpenDrive:
    """Parse OpenDRIVE XML text.

    Args:
        text: the XML document.
        source: name used in error messages (usually the file name).

    Returns:
        The parsed :class:`OpenDrive`.

    Raises:
        OpenDriveError: malformed XML, a root other than ``<OpenDRIVE>``, a missing or malformed
            attribute, an unsupported geometry type, duplicate ids (one line naming the road).
    """
    r = _Reader(source)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as err:
        raise OpenDriveError(f"{source}: not an XML document ({err})") from None
    if root.tag != "OpenDRIVE":
        raise OpenDriveError(
            f"{source}: the root element is <{root.tag}>, not <OpenDRIVE>: not an OpenDRIVE file"
        )
    header = root.find("header")
    rev = (1, 4)
    vendor = ""
    if header is not None:
        try:
            rev = (int(header.get("revMajor", 1)), int(header.get("revMinor", 4)))
        except ValueError:
            raise OpenDriveError(f"{source}: header: revMajor / revMinor are not integers") from None
        vendor = header.get("vendor", "")
    roads: dict[str, Road] = _by_id(r, root, "road", r.road)
    if not roads:
        raise OpenDriveError(f"{source}: the file holds no <road>")
    junctions: dict[str, Junction] = _by_id(r, root, "junction", r.junction)
    return OpenDrive(source=source, revision=rev, vendor=vendor, roads=roads, junctions=junctions)


def read_xodr(path: str | Path) -> tuple[str, bytes]:
    """The text of an OpenDRIVE file (``.xodr`` or gzip-compressed ``.xodr.gz``) and its raw bytes.

    Raises:
        OpenDriveError: a file that cannot be read, broken gzip data, text that is not UTF-8.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise OpenDriveError(f"{path}: cannot read the file ({err.strerror})") from None
    if raw[:2] == b"\x1f\x8b":
        try:
            raw = gzip.decompress(raw)
        except OSError as err:
            raise OpenDriveError(f"{path}: broken gzip data ({err})") from None
    try:
        return raw.decode("utf-8"), raw
    except UnicodeDecodeError:
        raise OpenDriveError(f"{path}: not UTF-8 text: not an OpenDRIVE file") from None


def read_opendrive(path: str | Path) -> OpenDrive:
    """Read and parse an OpenDRIVE file (``.xodr`` or ``.xodr.gz``); see :func:`parse_opendrive`."""
    return parse_opendrive(read_xodr(path)[0], source=Path(path).name)


_SNIPPET = """<OpenDRIVE><header revMajor="1" revMinor="4"/>
<road id="1" length="10" junction="-1"><planView>
<geometry s="0" x="0" y="0" hdg="0" length="10"><line/></geometry></planView>
<lanes><laneSection s="0"><center><lane id="0" type="none"/></center>
<right><lane id="-1" type="driving"><width sOffset="0" a="3.5" b="0" c="0" d="0"/></lane></right>
</laneSection></lanes></road></OpenDRIVE>"""
