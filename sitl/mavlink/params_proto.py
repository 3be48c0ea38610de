"""Parameter protocol over the one declaration table (sitl.params.ParamStore), as PX4 does it:

- PARAM_VALUE carries the 16-char id, the type (INT32 6, REAL32 9), a stable 0-based index
  (alphabetical, from the store) and the true count; ints are encoded bytewise in the float.
- PARAM_REQUEST_LIST sends every parameter; PARAM_REQUEST_READ by index when >= 0, else by
  name (unknown: no answer, as PX4).
- PARAM_SET applies only with the declared type and inside the range; otherwise the
  unchanged value is echoed and a STATUSTEXT says why. Accepted changes are broadcast, and
  so are values the vehicle changes itself (the node does that, at its next poll).
"""
from __future__ import annotations

import math
import time

from pymavlink.dialects.v20 import common as mav

from sitl.api import Severity
from sitl.mavlink.codec import float_to_int_bytewise, int_to_float_bytewise
from sitl.params import MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32, ParamStore

LIST_MAX_PER_S = 5          # full PARAM_REQUEST_LIST answers per peer per wall second
LIST_GLOBAL_PER_S = 10      # ... and for all peers together (fresh source ports share it)
LIST_PEERS_KEPT = 64
TYPE_NAMES = {MAV_PARAM_TYPE_INT32: "INT32", MAV_PARAM_TYPE_REAL32: "REAL32"}


def _id_str(raw) -> str:
    """param_id as text: pymavlink gives str (or bytes); strip NULs, tolerate garbage."""
    if isinstance(raw, (bytes, bytearray)):
        raw = raw.decode("ascii", errors="replace")
    return str(raw).split("\x00", 1)[0]


def param_value(store: ParamStore, name: str) -> mav.MAVLink_param_value_message:
    p = store.decl(name)
    v = store[name]
    if p.mav_type == MAV_PARAM_TYPE_INT32:
        fv = int_to_float_bytewise(int(v))
    else:
        fv = float(v)
    return mav.MAVLink_param_value_message(name.encode(), fv, p.mav_type, len(store),
                                           store.index(name))


def admit_list(node, msg, link, addr) -> bool:
    """Whether a PARAM_REQUEST_LIST may be answered (checked before it is logged: a refused
    one is counted, not written to the .tlog). At most LIST_MAX_PER_S lists per peer and
    LIST_GLOBAL_PER_S for all peers per wall second: one request is ~110 replies, so a
    flood (from one port or a spray of fresh ones) must not turn into a flood of replies
    that starves the vehicle and fills the disk, while a script calling MAVSDK's
    get_all_params a few times in a row is answered at once. The per-peer table is
    bounded (the least recently seen peer forgotten); forgetting cannot lift the global
    limit."""
    if getattr(msg, "target_system", 0) not in (0, node.sysid):
        return True   # not for us: the handler ignores it, no budget used
    now = time.monotonic()
    g = node.param_list_global            # [window start [s], lists in it]
    if now - g[0] >= 1.0:
        g[0], g[1] = now, 0
    sent = node.param_list_sent
    key = (link.name, addr)
    t0, n = sent.get(key, (-math.inf, 0))
    if now - t0 >= 1.0:
        t0, n = now, 0
    if n >= LIST_MAX_PER_S or g[1] >= LIST_GLOBAL_PER_S:
        return False
    if key in sent:
        del sent[key]                     # re-insert: the dict keeps recency order
    elif len(sent) >= LIST_PEERS_KEPT:
        del sent[next(iter(sent))]
    sent[key] = (t0, n + 1)
    g[1] += 1
    return True


def handle_request_list(node, msg, ctx) -> None:
    """The whole list to the requester (admitted by `admit_list`)."""
    if not node.for_us(msg, ctx):
        return
    store = node.vehicle.params
    for p in store.decls:
        node.reply(ctx, param_value(store, p.name))


def handle_request_read(node, msg, ctx) -> None:
    if not node.for_us(msg, ctx):
        return
    store = node.vehicle.params
    idx = msg.param_index
    if idx >= 0:
        p = store.by_index(idx)
        if p is None:  # as PX4: no answer (a STATUSTEXT would go to every GCS per bad read)
            return
        name = p.name
    else:
        name = _id_str(msg.param_id)
        if store.decl(name) is None:
            return
    node.reply(ctx, param_value(store, name))


def handle_set(node, msg, ctx) -> None:
    if not node.for_us(msg, ctx):
        return
    store = node.vehicle.params
    name = _id_str(msg.param_id)
    p = store.decl(name)
    if p is not None and msg.param_type == p.mav_type == MAV_PARAM_TYPE_INT32:
        value = float_to_int_bytewise(msg.param_value)
    else:
        value = msg.param_value
    if set_value(node, name, msg.param_type, value) is not None and p is not None:
        node.reply(ctx, param_value(store, name))   # refused: echo the unchanged value


def set_value(node, name: str, param_type: int, value: float | int) -> str | None:
    """Apply one parameter write as PARAM_SET does (the web console writes through here
    too): the declared type (``param_type`` a MAV_PARAM_TYPE) and range only. Accepted:
    every GCS gets the new PARAM_VALUE now; refused: a STATUSTEXT says why and the reason
    is returned (the caller echoes the unchanged value to the requester). ``value`` is the
    decoded number (an INT32 already unpacked from its bytewise float)."""
    store = node.vehicle.params
    p = store.decl(name)
    if p is None:
        err = f"Param set refused: unknown parameter {name[:24]!r}"
        node.statustext(Severity.WARNING, err)
        return err
    if param_type != p.mav_type:
        got = TYPE_NAMES.get(param_type, str(param_type))
        err = f"Param {name}: type {got} refused, it is {TYPE_NAMES[p.mav_type]}"
        node.statustext(Severity.WARNING, err)
        return err
    if p.mav_type != MAV_PARAM_TYPE_INT32:
        # the float32 on the wire, as its shortest decimal (0.7, not 0.699999988)
        value = float(f"{value:.7g}") if math.isfinite(value) else float(value)
    err = apply(node, name, value) if (p.mav_type == MAV_PARAM_TYPE_INT32
                                      or math.isfinite(value)) else f"{name}: {value} is not finite"
    if err:
        node.statustext(Severity.WARNING, err)
        return err
    return None


def apply(node, name: str, value) -> str | None:
    """Set a parameter (PARAM_SET, the web console, the shell's ``param set``): None when
    accepted, and then every GCS learns the new value (PX4 broadcasts PARAM_VALUE) once it
    is saved; else the reason."""
    store = node.vehicle.params
    err = store.set(name, value)
    if err is None:
        node.params_changed.pop(name, None)
        node.echo_saved(param_value(store, name))
    return err


HANDLERS = {
    "PARAM_REQUEST_LIST": handle_request_list,
    "PARAM_REQUEST_READ": handle_request_read,
    "PARAM_SET": handle_set,
}

#: Checks before a message is logged and handled: False = refused (counted, not logged).
GATES = {"PARAM_REQUEST_LIST": admit_list}
