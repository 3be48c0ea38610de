"""QGroundControl `.plan` files (JSON, ``fileType: Plan``): the mission, the geofence and
the rally points as the MAVLink items QGC would upload to PX4.

- mission: ``mission.items``: SimpleItems as they are (command, frame, params[7] with
  null = NaN, autoContinue), ComplexItems (survey, corridor scan, structure scan) by the
  SimpleItems QGC saved in them (``TransectStyleComplexItem.Items``); DO_JUMP's param1 is
  QGC's ``doJumpId`` of the target and becomes its sequence number, as QGC does on upload.
- geoFence: ``polygons`` (inclusion / exclusion: one NAV_FENCE_POLYGON_VERTEX_* per vertex,
  param1 = vertex count), ``circles`` (NAV_FENCE_CIRCLE_*, param1 = radius), and
  ``breachReturn`` (NAV_FENCE_RETURN_POINT), mission_type FENCE (1).
- rallyPoints: ``points`` [lat, lon, alt above home] -> NAV_RALLY_POINT, mission_type RALLY (2).

Errors are `PlanError` naming the file and the key at fault; nothing is half loaded.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from sitl.api import MissionItem

DO_JUMP = 177
FENCE_RETURN, POLY_INCL, POLY_EXCL, CIRCLE_INCL, CIRCLE_EXCL, RALLY = \
    5000, 5001, 5002, 5003, 5004, 5100
MISSION, FENCE, RALLY_TYPE = 0, 1, 2
FRAME_GLOBAL, FRAME_REL = 0, 3


class PlanError(ValueError):
    pass


@dataclass
class Plan:
    """The three item lists (each ready to upload, seq from 0) and the planned home."""
    mission: list[MissionItem] = field(default_factory=list)
    fence: list[MissionItem] = field(default_factory=list)
    rally: list[MissionItem] = field(default_factory=list)
    home: tuple[float, float, float] | None = None      # lat, lon [deg], alt AMSL [m]
    cruise_speed: float | None = None                   # [m/s] hoverSpeed (multicopter)


def _num(v, where: str) -> float:
    if v is None:
        return math.nan
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise PlanError(f"{where}: expected a number or null, got {v!r}")
    return float(v)


def _simple(d: dict, where: str) -> tuple[MissionItem, int | None]:
    if not isinstance(d, dict):
        raise PlanError(f"{where}: expected an item object")
    try:
        cmd, frame, params = int(d["command"]), int(d.get("frame", 2)), d["params"]
    except (KeyError, TypeError, ValueError) as e:
        raise PlanError(f"{where}: needs command, frame and params ({e})") from None
    if not isinstance(params, list) or len(params) != 7:
        raise PlanError(f"{where}.params: expected 7 values")
    p = [_num(x, f"{where}.params[{i}]") for i, x in enumerate(params)]
    glob = frame in (0, 3, 5, 6, 10, 11)
    if glob:
        if not (math.isfinite(p[4]) and math.isfinite(p[5])):
            x = y = 0
        else:
            x, y = int(round(p[4] * 1e7)), int(round(p[5] * 1e7))
    else:
        x = 0 if not math.isfinite(p[4]) else int(round(p[4]))
        y = 0 if not math.isfinite(p[5]) else int(round(p[5]))
    it = MissionItem(seq=0, frame=frame, command=cmd,
                     autocontinue=1 if d.get("autoContinue", True) else 0,
                     param1=p[0], param2=p[1], param3=p[2], param4=p[3], x=x, y=y, z=p[6])
    jid = d.get("doJumpId")
    return it, (int(jid) if isinstance(jid, int) else None)


def _mission(m: dict, path: str) -> list[MissionItem]:
    raw = m.get("items", [])
    if not isinstance(raw, list):
        raise PlanError(f"{path}: mission.items: expected a list")
    flat: list[tuple[MissionItem, int | None, str]] = []
    for i, d in enumerate(raw):
        where = f"{path}: mission.items[{i}]"
        if isinstance(d, dict) and d.get("type") == "ComplexItem":
            sub = (d.get("TransectStyleComplexItem") or {}).get("Items")
            if sub is None:
                sub = d.get("Items")
            if not isinstance(sub, list):
                raise PlanError(f"{where}: complex item without its saved Items")
            for k, s in enumerate(sub):
                it, jid = _simple(s, f"{where}.Items[{k}]")
                flat.append((it, jid, f"{where}.Items[{k}]"))
        else:
            it, jid = _simple(d, where)
            flat.append((it, jid, where))
    seq_of_jid = {jid: i for i, (_, jid, _) in enumerate(flat) if jid is not None}
    out = []
    for i, (it, _, where) in enumerate(flat):
        it.seq = i
        if it.command == DO_JUMP and math.isfinite(it.param1):
            target = int(it.param1)
            if target not in seq_of_jid:
                raise PlanError(f"{where}: DO_JUMP to doJumpId {target}, which no item has")
            it.param1 = float(seq_of_jid[target])
        out.append(it)
    return out


def _latlon(v, where: str) -> tuple[float, float]:
    if not (isinstance(v, list) and len(v) >= 2):
        raise PlanError(f"{where}: expected [lat, lon]")
    return _num(v[0], where), _num(v[1], where)


def _fence(g: dict, path: str) -> list[MissionItem]:
    out: list[MissionItem] = []

    def add(cmd, lat, lon, p1=0.0, z=0.0, frame=FRAME_GLOBAL):
        out.append(MissionItem(seq=len(out), frame=frame, command=cmd, param1=p1,
                               x=int(round(lat * 1e7)), y=int(round(lon * 1e7)), z=z,
                               mission_type=FENCE))
    for i, poly in enumerate(g.get("polygons", [])):
        where = f"{path}: geoFence.polygons[{i}]"
        pts = poly.get("polygon") if isinstance(poly, dict) else None
        if not isinstance(pts, list):
            raise PlanError(f"{where}: expected {{polygon: [[lat, lon], ...], inclusion}}")
        cmd = POLY_INCL if poly.get("inclusion", True) else POLY_EXCL
        for k, pt in enumerate(pts):
            lat, lon = _latlon(pt, f"{where}.polygon[{k}]")
            add(cmd, lat, lon, float(len(pts)))
    for i, c in enumerate(g.get("circles", [])):
        where = f"{path}: geoFence.circles[{i}]"
        circ = c.get("circle") if isinstance(c, dict) else None
        if not isinstance(circ, dict):
            raise PlanError(f"{where}: expected {{circle: {{center, radius}}, inclusion}}")
        lat, lon = _latlon(circ.get("center"), f"{where}.circle.center")
        add(CIRCLE_INCL if c.get("inclusion", True) else CIRCLE_EXCL, lat, lon,
            _num(circ.get("radius"), f"{where}.circle.radius"))
    br = g.get("breachReturn")
    if isinstance(br, list) and len(br) >= 3 and all(isinstance(x, (int, float)) for x in br):
        add(FENCE_RETURN, br[0], br[1], z=float(br[2]), frame=FRAME_REL)
    return out


def _rally(r: dict, path: str) -> list[MissionItem]:
    out = []
    for i, pt in enumerate(r.get("points", [])):
        where = f"{path}: rallyPoints.points[{i}]"
        if not (isinstance(pt, list) and len(pt) == 3):
            raise PlanError(f"{where}: expected [lat, lon, alt]")
        lat, lon, alt = (_num(x, where) for x in pt)
        out.append(MissionItem(seq=i, frame=FRAME_REL, command=RALLY,
                               x=int(round(lat * 1e7)), y=int(round(lon * 1e7)), z=alt,
                               mission_type=RALLY_TYPE))
    return out


def as_dicts(items: list[MissionItem]) -> list[dict]:
    """Items in `sitl.client.VehicleClient.upload_mission`'s form."""
    return [{"frame": it.frame, "command": it.command, "p1": it.param1, "p2": it.param2,
             "p3": it.param3, "p4": it.param4, "x": it.x, "y": it.y, "z": it.z}
            for it in items]


def load_plan(path: str | Path) -> Plan:
    """Read a QGroundControl .plan file (PlanError on anything it cannot use)."""
    p = str(path)
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, ValueError) as e:
        raise PlanError(f"{p}: cannot read the plan: {e}") from None
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise PlanError(f"{p}: not a QGroundControl plan (fileType must be \"Plan\")")
    m = doc.get("mission") or {}
    plan = Plan(mission=_mission(m, p), fence=_fence(doc.get("geoFence") or {}, p),
                rally=_rally(doc.get("rallyPoints") or {}, p))
    h = m.get("plannedHomePosition")
    if isinstance(h, list) and len(h) == 3:
        plan.home = tuple(_num(x, f"{p}: mission.plannedHomePosition") for x in h)
    if isinstance(m.get("hoverSpeed"), (int, float)):
        plan.cruise_speed = float(m["hoverSpeed"])
    return plan


def plan_action(v, key: str, val: dict, base_dir: Path) -> dict:
    """A scenario's ``mission: {plan: FILE.plan, start: false}`` (FILE relative to the
    scenario file), validated and loaded: {"plan": path, "items": Plan, "start": bool}."""
    v.mapping(key, val, ("plan", "start"), ("plan",))
    if not isinstance(val["plan"], str):
        raise v.err(f"{key}.plan", "expected the path of a QGroundControl .plan file")
    path = (base_dir / val["plan"]).resolve()
    try:
        plan = load_plan(path)
    except PlanError as e:
        raise v.err(f"{key}.plan", str(e)) from None
    if not plan.mission:
        raise v.err(f"{key}.plan", f"{path}: the plan has no mission items")
    start = val.get("start", False)
    if not isinstance(start, bool):
        raise v.err(f"{key}.start", f"expected true or false, got {start!r}")
    return {"plan": str(path), "items": plan, "start": start}
