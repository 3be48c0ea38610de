"""The stored geofence and rally points (MAV_MISSION_TYPE_FENCE and _RALLY, as PX4 keeps
them): what they may contain, their geometry in the local NED frame, and the one test
"inside the fence" (storage, validation and geometry only; the breach monitor is
sitl/commander/geofence.py, the MAVLink exchange sitl/mavlink/mission_proto.py).

Fence items (PX4's mavlink_mission.cpp / geofence.cpp):
- NAV_FENCE_POLYGON_VERTEX_INCLUSION (5001) / _EXCLUSION (5002): one item per vertex,
  param1 = the polygon's vertex count (the same on each of its vertices, >= 3), x/y lat/lon;
- NAV_FENCE_CIRCLE_INCLUSION (5003) / _EXCLUSION (5004): param1 radius [m] > 0, x/y centre;
- NAV_FENCE_RETURN_POINT (5000): x/y lat/lon, z altitude; stored and echoed.
Rally items: NAV_RALLY_POINT (5100), x/y lat/lon, z altitude in the item's frame.

Inside (PX4's Geofence::checkPolygons): inside no exclusion area, and inside at least one
inclusion area when there is one. Every upload is checked whole before it is stored: a
refused upload leaves the stored fence (rally points) as they were.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from sitl.api import FRAME_GLOBAL_AMSL, FRAME_GLOBAL_REL, FRAME_GLOBAL_TERRAIN, MissionItem
from sitl.mission.store import Rejection

MISSION_TYPE_FENCE, MISSION_TYPE_RALLY = 1, 2
FENCE_RETURN, POLY_IN, POLY_OUT, CIRCLE_IN, CIRCLE_OUT = 5000, 5001, 5002, 5003, 5004
RALLY_POINT = 5100
FENCE_CMDS = {FENCE_RETURN: "FENCE_RETURN_POINT", POLY_IN: "FENCE_POLYGON_VERTEX_INCLUSION",
              POLY_OUT: "FENCE_POLYGON_VERTEX_EXCLUSION", CIRCLE_IN: "FENCE_CIRCLE_INCLUSION",
              CIRCLE_OUT: "FENCE_CIRCLE_EXCLUSION"}
GLOBAL_FRAMES = FRAME_GLOBAL_AMSL + FRAME_GLOBAL_REL + FRAME_GLOBAL_TERRAIN
MAX_FENCE_ITEMS = 256      # PX4 SITL's dataman holds a few hundred fence vertices
MAX_RALLY_ITEMS = 32
MAX_RADIUS = 100_000.0     # [m] a circle fence larger than this is a typo
MAX_RALLY_ALT = 10_000.0   # [m] |altitude| of a rally point


class Polygon(NamedTuple):
    inclusion: bool
    ne: tuple[tuple[float, float], ...]   # [m] vertices, local north/east
    first_seq: int


class Circle(NamedTuple):
    inclusion: bool
    n: float            # [m] centre, local NED
    e: float
    r: float            # [m]
    seq: int


def _name(it: MissionItem) -> str:
    return f"item {it.seq} ({FENCE_CMDS.get(it.command, 'RALLY_POINT')})"


def _check_position(it: MissionItem, what: str) -> Rejection | None:
    """NaN / out-of-range lat/lon (degE7 in x/y) and a non-finite altitude."""
    for v, f, lim, name in ((it.x, "x", 90e7, "latitude"), (it.y, "y", 180e7, "longitude")):
        if not (isinstance(v, int) or math.isfinite(v)) or not -lim <= v <= lim:
            return Rejection(f"{what}: {name} out of range", f)
    if it.x == 0 and it.y == 0:
        return Rejection(f"{what}: no position (lat/lon 0/0)", "x")
    if not math.isfinite(it.z):
        return Rejection(f"{what}: altitude is not a number", "z")
    if it.frame not in GLOBAL_FRAMES:
        return Rejection(f"{what}: frame {it.frame} not supported (use a global frame)", "frame")
    return None


def check_fence_item(it: MissionItem) -> Rejection | None:
    """None if ``it`` may be part of a fence, else why (naming the item and the field)."""
    if it.command not in FENCE_CMDS:
        return Rejection(f"item {it.seq}: command {it.command} is not a fence item", "command")
    what = _name(it)
    for k, v in ((1, it.param1), (2, it.param2), (3, it.param3), (4, it.param4)):
        if math.isinf(v) or (k == 1 and it.command != FENCE_RETURN and math.isnan(v)):
            return Rejection(f"{what}: param{k} is not a number", f"param{k}")
    why = _check_position(it, what)
    if why:
        return why
    if it.command in (POLY_IN, POLY_OUT):
        if it.param1 != int(it.param1) or it.param1 < 3:
            return Rejection(f"{what}: a polygon needs at least 3 vertices "
                             f"(vertex count {it.param1:g})", "param1")
    elif it.command in (CIRCLE_IN, CIRCLE_OUT):
        if not 0.0 < it.param1 <= MAX_RADIUS:
            return Rejection(f"{what}: radius {it.param1:g} m must be > 0 and "
                             f"<= {MAX_RADIUS:g}", "param1")
    return None


def check_rally_item(it: MissionItem) -> Rejection | None:
    """None if ``it`` is a rally point this vehicle can return to, else why."""
    if it.command != RALLY_POINT:
        return Rejection(f"item {it.seq}: command {it.command} is not a rally point", "command")
    what = f"item {it.seq} (RALLY_POINT)"
    for k, v in ((1, it.param1), (2, it.param2), (3, it.param3), (4, it.param4)):
        if math.isinf(v):
            return Rejection(f"{what}: param{k} is infinite", f"param{k}")
    why = _check_position(it, what)
    if why:
        return why
    if abs(it.z) > MAX_RALLY_ALT:
        return Rejection(f"{what}: altitude {it.z:g} m out of range", "z")
    return None


def _segments_cross(a, b, c, d) -> bool:
    """Whether the closed segments ab and cd intersect (touching counts)."""
    def orient(p, q, r):
        v = (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
        return 0 if abs(v) < 1e-9 else (1 if v > 0 else -1)

    def on(p, q, r):   # r on segment pq, given collinear
        return min(p[0], q[0]) - 1e-9 <= r[0] <= max(p[0], q[0]) + 1e-9 and \
            min(p[1], q[1]) - 1e-9 <= r[1] <= max(p[1], q[1]) + 1e-9
    o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
    if o1 != o2 and o3 != o4:
        return True
    return (o1 == 0 and on(a, b, c)) or (o2 == 0 and on(a, b, d)) or \
        (o3 == 0 and on(c, d, a)) or (o4 == 0 and on(c, d, b))


def self_intersecting(ne) -> bool:
    """Whether the closed polygon through ``ne`` crosses itself (non-adjacent edges meet)."""
    n = len(ne)
    for i in range(n):
        a, b = ne[i], ne[(i + 1) % n]
        for j in range(i + 1, n):
            if j == i or (j + 1) % n == i or j == (i + 1) % n:
                continue      # adjacent edges share a vertex
            if _segments_cross(a, b, ne[j], ne[(j + 1) % n]):
                return True
    return False


def inside_polygon(ne, n: float, e: float) -> bool:
    """Even-odd rule: (n, e) [m] inside the polygon of vertices ``ne``."""
    inside = False
    k = len(ne)
    for i in range(k):
        (n1, e1), (n2, e2) = ne[i], ne[i - 1]
        if (e1 > e) != (e2 > e) and n < (n2 - n1) * (e - e1) / (e2 - e1) + n1:
            inside = not inside
    return inside


def parse_fence(items: list[MissionItem], home) -> tuple[list, list, MissionItem | None] | Rejection:
    """The polygons, circles and return point of a whole fence upload (local NED around
    ``home``, a frames.Home), or the Rejection of the first item at fault."""
    if len(items) > MAX_FENCE_ITEMS:
        return Rejection(f"{len(items)} fence items (max {MAX_FENCE_ITEMS})", "count")
    polys, circles, ret = [], [], None
    i = 0
    while i < len(items):
        it = items[i]
        why = check_fence_item(it)
        if why:
            return why
        if it.command == FENCE_RETURN:
            ret = it
            i += 1
            continue
        n, e, _ = home.lla_to_ned(it.x * 1e-7, it.y * 1e-7, home.alt_amsl)
        if it.command in (CIRCLE_IN, CIRCLE_OUT):
            circles.append(Circle(it.command == CIRCLE_IN, n, e, float(it.param1), it.seq))
            i += 1
            continue
        count = int(it.param1)
        group = items[i:i + count]
        if len(group) < count or any(g.command != it.command or g.param1 != it.param1
                                     for g in group):
            return Rejection(f"{_name(it)}: polygon of {count} vertices is incomplete "
                             f"(items {i}..{i + count - 1} must be its vertices)", "param1")
        pts = []
        for g in group:
            why = check_fence_item(g)
            if why:
                return why
            gn, ge, _ = home.lla_to_ned(g.x * 1e-7, g.y * 1e-7, home.alt_amsl)
            pts.append((gn, ge))
        if self_intersecting(pts):
            return Rejection(f"{_name(it)}: polygon of items {i}..{i + count - 1} "
                             "crosses itself", "polygon")
        polys.append(Polygon(it.command == POLY_IN, tuple(pts), it.seq))
        i += count
    return polys, circles, ret


class FenceStore:
    """The one stored geofence: items verbatim (downloads echo them), and their geometry
    in the local frame of ``home`` (the frame's fixed geodetic origin)."""

    def __init__(self, home) -> None:
        self.home = home
        self.items: list[MissionItem] = []
        self.polygons: list[Polygon] = []
        self.circles: list[Circle] = []
        self.return_point: MissionItem | None = None

    def replace(self, items: list[MissionItem]) -> Rejection | None:
        """Store ``items`` if the whole fence is valid (else keep the old, return why)."""
        parsed = parse_fence(items, self.home)
        if isinstance(parsed, Rejection):
            return parsed
        self.items = list(items)
        self.polygons, self.circles, self.return_point = parsed
        return None

    @property
    def has_areas(self) -> bool:
        return bool(self.polygons or self.circles)

    @property
    def has_inclusion(self) -> bool:
        return any(p.inclusion for p in self.polygons) or any(c.inclusion for c in self.circles)

    def inside(self, n: float, e: float) -> bool:
        """(n, e) [m, local NED] is allowed: in no exclusion area and, if there are
        inclusion areas, in at least one of them (no areas: everywhere)."""
        had_incl = in_incl = False
        for c in self.circles:
            inside = (n - c.n) ** 2 + (e - c.e) ** 2 <= c.r * c.r
            if c.inclusion:
                had_incl = True
                in_incl = in_incl or inside
            elif inside:
                return False
        for p in self.polygons:
            inside = inside_polygon(p.ne, n, e)
            if p.inclusion:
                had_incl = True
                in_incl = in_incl or inside
            elif inside:
                return False
        return in_incl or not had_incl


class RallyStore:
    """The stored rally points: items verbatim and their positions in local NED [m]."""

    def __init__(self, home) -> None:
        self.home = home
        self.items: list[MissionItem] = []
        self.points_ned: tuple[tuple[float, float, float], ...] = ()

    def replace(self, items: list[MissionItem]) -> Rejection | None:
        if len(items) > MAX_RALLY_ITEMS:
            return Rejection(f"{len(items)} rally points (max {MAX_RALLY_ITEMS})", "count")
        pts = []
        for it in items:
            why = check_rally_item(it)
            if why:
                return why
            h = self.home
            alt = it.z if it.frame in FRAME_GLOBAL_AMSL else h.alt_amsl + it.z
            pts.append(h.lla_to_ned(it.x * 1e-7, it.y * 1e-7, alt))
        self.items = list(items)
        self.points_ned = tuple(pts)
        return None
