"""Mission protocol for the three mission types PX4 has: the mission (0), the geofence
(MAV_MISSION_TYPE_FENCE, 1) and the rally points (MAV_MISSION_TYPE_RALLY, 2).

Upload:   MISSION_COUNT -> MISSION_REQUEST_INT(seq) ... -> MISSION_ITEM_INT -> MISSION_ACK.
          One upload at a time; the partner's retransmissions are answered by re-requesting
          the expected seq; a silent partner is re-asked every REQUEST_RETRY_S and the
          upload is cancelled after MAX_RETRIES.
Download: MISSION_REQUEST_LIST -> MISSION_COUNT; MISSION_REQUEST(_INT)(seq) -> the stored
          item, verbatim (stateless by seq, so client retries are harmless).
Clear:    MISSION_CLEAR_ALL -> MISSION_ACK (type 255: all three). Set current:
          MISSION_SET_CURRENT -> MISSION_CURRENT.

The vehicle holds what is stored and decides what it accepts (``mission_check`` /
``fence_check`` / ``rally_check`` item by item, then ``*_set`` for the whole list, all
or nothing: the rules are in sitl/mission/); a refusal ends the upload with the
MAV_MISSION_RESULT of the field at fault and a STATUSTEXT naming the item. Only encoding
and the exchange are here; the table `KINDS` maps a mission type to its vehicle calls.
"""
from __future__ import annotations

import math
import time

from pymavlink.dialects.v20 import common as mav

from typing import NamedTuple

from sitl.api import FRAME_GLOBAL_AMSL, FRAME_GLOBAL_REL, FRAME_GLOBAL_TERRAIN, MissionItem, Severity
from sitl.mission.fence import (MAX_FENCE_ITEMS, MAX_RALLY_ITEMS, MISSION_TYPE_FENCE,
                                MISSION_TYPE_RALLY)
from sitl.mission.store import (MAX_ITEMS, MISSION_TYPE_MISSION, Rejection,  # noqa: F401 (MAX_ITEMS)
                          check_count)

REQUEST_RETRY_S = 0.5      # [s] wall time (clients time out and retry in wall time)
MAX_RETRIES = 5
INT32_MIN, INT32_MAX = -(1 << 31), (1 << 31) - 1
# x/y are lat/lon (degE7 in MISSION_ITEM_INT, float deg in MISSION_ITEM)
GLOBAL_FRAMES = FRAME_GLOBAL_AMSL + FRAME_GLOBAL_REL + FRAME_GLOBAL_TERRAIN
# the field a refusal names (sitl.mission.Rejection.field) -> MAV_MISSION_RESULT
_RESULT_OF_FIELD = {"frame": mav.MAV_MISSION_UNSUPPORTED_FRAME,
                    "param1": mav.MAV_MISSION_INVALID_PARAM1,
                    "param2": mav.MAV_MISSION_INVALID_PARAM2,
                    "param3": mav.MAV_MISSION_INVALID_PARAM3,
                    "param4": mav.MAV_MISSION_INVALID_PARAM4,
                    "x": mav.MAV_MISSION_INVALID_PARAM5_X,
                    "y": mav.MAV_MISSION_INVALID_PARAM6_Y,
                    "z": mav.MAV_MISSION_INVALID_PARAM7,
                    "command": mav.MAV_MISSION_UNSUPPORTED,
                    "type": mav.MAV_MISSION_UNSUPPORTED,
                    "count": mav.MAV_MISSION_NO_SPACE,
                    "polygon": mav.MAV_MISSION_INVALID}
MISSION_TYPE_ALL = 255


class Kind(NamedTuple):
    """A mission type: its name in STATUSTEXTs, the most items it takes and the vehicle's
    calls (attribute names of `VehicleView`)."""
    name: str
    max_items: int
    check: str
    set: str
    clear: str
    items: str


KINDS = {MISSION_TYPE_MISSION: Kind("Mission", MAX_ITEMS, "mission_check", "mission_set",
                                    "mission_clear", "mission_items"),
         MISSION_TYPE_FENCE: Kind("Geofence", MAX_FENCE_ITEMS, "fence_check", "fence_set",
                                  "fence_clear", "fence_items"),
         MISSION_TYPE_RALLY: Kind("Rally point", MAX_RALLY_ITEMS, "rally_check", "rally_set",
                                  "rally_clear", "rally_items")}


def _error_code(reason: Rejection, default: int = mav.MAV_MISSION_INVALID) -> int:
    """MAV_MISSION_RESULT for a refusal (by the field a Rejection names)."""
    return _RESULT_OF_FIELD.get(getattr(reason, "field", None), default)


def item_from_msg(msg) -> MissionItem:
    """MISSION_ITEM_INT (or legacy float MISSION_ITEM, converted to degE7) -> MissionItem."""
    x, y = msg.x, msg.y
    if msg.get_type() == "MISSION_ITEM":
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError("x/y must be finite")
        if msg.frame in GLOBAL_FRAMES:
            x, y = round(x * 1e7), round(y * 1e7)
        else:
            x, y = round(x * 1e4), round(y * 1e4)
        # stored verbatim and echoed as MISSION_ITEM_INT: x/y must fit its int32 fields
        if not (INT32_MIN <= x <= INT32_MAX and INT32_MIN <= y <= INT32_MAX):
            raise ValueError("x/y out of range")
    return MissionItem(seq=msg.seq, frame=msg.frame, command=msg.command, current=msg.current,
                       autocontinue=msg.autocontinue, param1=msg.param1, param2=msg.param2,
                       param3=msg.param3, param4=msg.param4, x=int(x), y=int(y), z=msg.z,
                       mission_type=msg.mission_type)


def item_to_msg(it: MissionItem, target: tuple[int, int], as_int: bool):
    ts, tc = target
    if as_int:
        return mav.MAVLink_mission_item_int_message(
            ts, tc, it.seq, it.frame, it.command, it.current, it.autocontinue, it.param1,
            it.param2, it.param3, it.param4, it.x, it.y, it.z, it.mission_type)
    scale = 1e-7 if it.frame in GLOBAL_FRAMES else 1e-4
    return mav.MAVLink_mission_item_message(
        ts, tc, it.seq, it.frame, it.command, it.current, it.autocontinue, it.param1,
        it.param2, it.param3, it.param4, it.x * scale, it.y * scale, it.z, it.mission_type)


class _Upload:
    def __init__(self, ctx, count: int, use_int: bool, mission_type: int = MISSION_TYPE_MISSION):
        self.ctx = ctx
        self.count = count
        self.mission_type = mission_type
        self.items: list[MissionItem] = []
        self.use_int = use_int
        self.last_s = time.monotonic()
        self.retries = 0


class MissionProtocol:
    def __init__(self, node):
        self.node = node
        self.upload: _Upload | None = None
        # (addr, sysid, last seq, result) of the upload that just ended: a partner that
        # missed the final MISSION_ACK resends the last item and gets the ACK again (PX4)
        self._done: tuple | None = None

    # --- helpers
    def _ack(self, ctx, result: int, mission_type: int = MISSION_TYPE_MISSION) -> None:
        self.node.reply(ctx, mav.MAVLink_mission_ack_message(
            ctx.sysid, ctx.compid, result, mission_type))

    def _request(self, up: _Upload) -> None:
        seq = len(up.items)
        ctx = up.ctx
        if up.use_int:
            m = mav.MAVLink_mission_request_int_message(ctx.sysid, ctx.compid, seq,
                                                        up.mission_type)
        else:
            m = mav.MAVLink_mission_request_message(ctx.sysid, ctx.compid, seq, up.mission_type)
        up.last_s = time.monotonic()
        self.node.reply(ctx, m)

    def _type_ok(self, msg, ctx, allow_all: bool = False) -> bool:
        mt = getattr(msg, "mission_type", 0)
        if mt not in KINDS and not (allow_all and mt == MISSION_TYPE_ALL):
            self._ack(ctx, mav.MAV_MISSION_UNSUPPORTED, mt)
            return False
        return True

    def _refuse(self, ctx, code: int, why: str, mt: int = MISSION_TYPE_MISSION) -> None:
        self.upload = None
        self.node.statustext(Severity.WARNING, f"{KINDS[mt].name} upload refused: {why}")
        self._ack(ctx, code, mt)

    def _call(self, mt: int, what: str, *args):
        return getattr(self.node.vehicle, getattr(KINDS[mt], what))(*args)

    # --- upload
    def on_count(self, msg, ctx) -> None:
        if not self.node.for_us(msg, ctx) or not self._type_ok(msg, ctx):
            return
        mt = msg.mission_type
        self._done = None
        if msg.count == 0:
            self.upload = None
            r = self._call(mt, "clear")
            self._ack(ctx, mav.MAV_MISSION_ACCEPTED if r.ok else mav.MAV_MISSION_DENIED, mt)
            if not r.ok:
                self.node.explain_refusal(r.reason)
            return
        limit = KINDS[mt].max_items
        if msg.count > limit:             # refused at once, before any item is sent
            self._refuse(ctx, mav.MAV_MISSION_NO_SPACE, f"{msg.count} items (max {limit})", mt)
            return
        # MAVSDK for PX4 only accepts MISSION_REQUEST_INT; always use it.
        self.upload = _Upload(ctx, msg.count, use_int=True, mission_type=mt)
        self._request(self.upload)

    def on_item(self, msg, ctx) -> None:
        if not self.node.for_us(msg, ctx) or not self._type_ok(msg, ctx):
            return
        up = self.upload
        mt = msg.mission_type
        if up is None:
            d = self._done
            if d is not None and d[:3] == (ctx.addr, ctx.sysid, msg.seq) and d[4] == mt:
                self._ack(ctx, d[3], mt)  # the final ACK was lost: send it again
            return  # else an item nobody asked for
        if (ctx.addr, ctx.sysid) != (up.ctx.addr, up.ctx.sysid):
            self._ack(ctx, mav.MAV_MISSION_DENIED, mt)  # another client mid-upload: busy
            return
        if mt != up.mission_type:
            self._refuse(ctx, mav.MAV_MISSION_INVALID,
                         f"item {msg.seq} of mission type {mt} in an upload of type "
                         f"{up.mission_type}", up.mission_type)
            return
        expected = len(up.items)
        if msg.seq != expected:
            self._request(up)  # out of order or duplicate: ask again for what we need
            return
        try:
            item = item_from_msg(msg)
        except ValueError as e:
            self._refuse(ctx, mav.MAV_MISSION_INVALID, f"item {msg.seq}: {e}", mt)
            return
        reason = self._call(mt, "check", item)
        if reason:
            self._refuse(ctx, _error_code(reason),
                         reason if str(reason).startswith("item ") else f"item {msg.seq}: {reason}",
                         mt)
            return
        up.items.append(item)
        up.retries = 0
        if len(up.items) < up.count:
            self._request(up)
            return
        self.upload = None
        r = self._call(mt, "set", up.items)
        result = mav.MAV_MISSION_ACCEPTED if r.ok else _error_code(r.reason, mav.MAV_MISSION_ERROR)
        if not r.ok:
            self.node.explain_refusal(r.reason)
        self._ack(ctx, result, mt)
        self._done = (ctx.addr, ctx.sysid, msg.seq, result, mt)

    def poll(self) -> None:
        """Re-request a missing item after a silence; give up after MAX_RETRIES."""
        up = self.upload
        if up is None or time.monotonic() - up.last_s < REQUEST_RETRY_S:
            return
        up.retries += 1
        if up.retries > MAX_RETRIES:
            self._refuse(up.ctx, mav.MAV_MISSION_OPERATION_CANCELLED,
                         f"no item {len(up.items)} after {MAX_RETRIES} requests",
                         up.mission_type)
            return
        self._request(up)

    # --- download
    def on_request_list(self, msg, ctx) -> None:
        if not self.node.for_us(msg, ctx) or not self._type_ok(msg, ctx):
            return
        mt = msg.mission_type
        n = len(getattr(self.node.vehicle, KINDS[mt].items))
        self.node.reply(ctx, mav.MAVLink_mission_count_message(ctx.sysid, ctx.compid, n, mt))

    def on_request(self, msg, ctx) -> None:
        if not self.node.for_us(msg, ctx) or not self._type_ok(msg, ctx):
            return
        mt = msg.mission_type
        items = getattr(self.node.vehicle, KINDS[mt].items)
        if not 0 <= msg.seq < len(items):
            self.node.statustext(Severity.WARNING, f"{KINDS[mt].name} request: no item "
                                 f"{msg.seq} (have {len(items)})")
            self._ack(ctx, mav.MAV_MISSION_INVALID_SEQUENCE, mt)
            return
        it = items[msg.seq]
        self.node.reply(ctx, item_to_msg(it, (ctx.sysid, ctx.compid),
                                         as_int=msg.get_type() == "MISSION_REQUEST_INT"))

    def on_ack(self, msg, ctx) -> None:
        pass  # end of a download: nothing to release (downloads are stateless)

    # --- clear / current
    def on_clear_all(self, msg, ctx) -> None:
        if not self.node.for_us(msg, ctx) or not self._type_ok(msg, ctx, allow_all=True):
            return
        self.upload = None
        self._done = None
        mt = msg.mission_type
        ok = True
        for t in (KINDS if mt == MISSION_TYPE_ALL else (mt,)):
            r = self._call(t, "clear")
            if not r.ok:
                ok = False
                self.node.explain_refusal(r.reason)
        self._ack(ctx, mav.MAV_MISSION_ACCEPTED if ok else mav.MAV_MISSION_DENIED, mt)

    def on_set_current(self, msg, ctx) -> None:
        if not self.node.for_us(msg, ctx):
            return
        r = self.node.vehicle.mission_set_current(msg.seq)
        if not r.ok:
            self.node.explain_refusal(r.reason)
        self.node.reply(ctx, self.node.streams.build("MISSION_CURRENT"))

    def handlers(self) -> dict:
        return {
            "MISSION_COUNT": self.on_count,
            "MISSION_ITEM_INT": self.on_item,
            "MISSION_ITEM": self.on_item,
            "MISSION_REQUEST_LIST": self.on_request_list,
            "MISSION_REQUEST_INT": self.on_request,
            "MISSION_REQUEST": self.on_request,
            "MISSION_ACK": self.on_ack,
            "MISSION_CLEAR_ALL": self.on_clear_all,
            "MISSION_SET_CURRENT": self.on_set_current,
        }
