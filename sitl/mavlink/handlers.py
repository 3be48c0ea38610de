"""Received messages: a table message type -> handler(node, msg, ctx).

Every handler runs inside the datagram callback (lowest ACK latency) and must not raise;
`dispatch` still guards each call so that a bug answers FAILED (for commands) and never
stops the receive path.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mav

from sitl.api import Mode, Severity
from sitl.mavlink import camera, commands, geo, offboard, params_proto
from sitl.mavlink.commands import Cmd, Denied

commands.TABLE.update(camera.COMMANDS)   # issue 11: camera, gimbal, ROI, servo, land start

MAV_TYPE_GCS = mav.MAV_TYPE_GCS
commands.TABLE.update(geo.COMMANDS)      # issue 11: DO_ORBIT


@dataclass
class Ctx:
    """Where a message came from: answers go back to (link, addr)."""

    link: object        # transport.Link
    addr: tuple
    sysid: int
    compid: int


# --- commands ------------------------------------------------------------------------

def _cmd_from_msg(msg, ctx: Ctx) -> Cmd:
    if msg.get_type() == "COMMAND_INT":
        p = (0.0, msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z)
        return Cmd(msg.command, p, True, msg.frame, ctx)
    p = (0.0, msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6,
         msg.param7)
    return Cmd(msg.command, p, False, 0, ctx)


def handle_command(node, msg, ctx: Ctx) -> None:
    """Exactly one COMMAND_ACK per COMMAND_LONG / COMMAND_INT addressed to us."""
    if msg.target_component == camera.COMPID:     # the camera component answers itself
        camera.handle_command(node, msg, ctx)
        return
    if not node.for_us(msg, ctx):
        return
    c = _cmd_from_msg(msg, ctx)
    result = run_command(node, c)
    node.reply(ctx, mav.MAVLink_command_ack_message(
        c.command, result, 0, 0, ctx.sysid, ctx.compid))
    for m in c.after:
        if m is not None:
            node.reply(ctx, m)


def run_command(node, c: Cmd) -> int:
    """One command through the TABLE, as COMMAND_LONG/INT runs it (the web console sends
    its commands through here too): returns the MAV_RESULT; a denial is explained by a
    STATUSTEXT; ``c.after`` holds what to send after the ACK."""
    fn = commands.TABLE.get(c.command)
    if fn is None:
        return commands.UNSUPPORTED
    try:
        return fn(node, c)
    except Denied as e:
        node.statustext(Severity.WARNING, f"Command {c.command} denied: {e}")
        c.after.clear()
        return commands.DENIED
    except Exception as e:  # a bug must still produce the one ACK
        node.log_error(f"command {c.command}", e)
        c.after.clear()
        return commands.FAILED


# --- link-level messages ----------------------------------------------------------------

def handle_heartbeat(node, msg, ctx: Ctx) -> None:
    if msg.type == MAV_TYPE_GCS:
        node.gcs_heartbeat(ctx, msg)


def handle_ping(node, msg, ctx: Ctx) -> None:
    # A request has target 0/0; a PING addressed to us is an answer to someone's ping.
    if msg.target_system != 0 or msg.target_component != 0:
        return
    node.reply(ctx, mav.MAVLink_ping_message(msg.time_usec, msg.seq, ctx.sysid, ctx.compid))


def handle_timesync(node, msg, ctx: Ctx) -> None:
    if msg.tc1 != 0:
        return  # an answer to a request we never send
    node.reply(ctx, mav.MAVLink_timesync_message(node.vehicle.t_us * 1000, msg.ts1))


def handle_set_mode(node, msg, ctx: Ctx) -> None:
    """QGC's SET_MODE (#11): no ACK, the heartbeat shows the result."""
    if msg.target_system != node.sysid:
        return
    if not msg.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        node.statustext(Severity.WARNING, "Mode change refused: only PX4 custom modes")
        return
    mode = Mode.from_custom_mode(msg.custom_mode)
    if mode is None:
        node.statustext(Severity.WARNING,
                        f"Mode change refused: unknown custom mode {msg.custom_mode}")
        return
    r = node.vehicle.set_mode(mode)
    if not r.ok:
        node.explain_refusal(r.reason)


def handle_manual_control(node, msg, ctx: Ctx) -> None:
    if msg.target != node.sysid and msg.target != 0:
        return
    try:
        roll, pitch, yaw, thr = offboard.manual_control(msg)
    except offboard.Invalid:
        node.count_bad("MANUAL_CONTROL")
        return
    node.manual_control(roll, pitch, yaw, thr)


def _setpoint(node, msg, ctx: Ctx, build) -> None:
    if not node.for_us(msg, ctx):
        return
    try:
        sp = build()
    except offboard.Invalid:
        node.count_bad(msg.get_type())
        return
    node.offboard_setpoint(sp)


def handle_local_ned(node, msg, ctx: Ctx) -> None:
    v = node.vehicle
    _setpoint(node, msg, ctx, lambda: offboard.local_ned(msg, v.state, v.t_us))


def handle_global_int(node, msg, ctx: Ctx) -> None:
    v = node.vehicle
    _setpoint(node, msg, ctx, lambda: offboard.global_int(msg, v.state, v.home, v.t_us))


def handle_attitude_target(node, msg, ctx: Ctx) -> None:
    v = node.vehicle
    _setpoint(node, msg, ctx, lambda: offboard.attitude(msg, v.t_us))


# MAVLink FTP: this vehicle has no file system. Every request is answered at once (session
# ends ACKed, the rest NAKed) so that a client trying FTP first, as MAVProxy does for its
# parameter download, falls back to PARAM_REQUEST_LIST now instead of after its timeout.
# FTP is not in AUTOPILOT_VERSION's capabilities.
FTP_TERMINATE, FTP_RESET, FTP_LIST, FTP_OPEN_RO = 1, 2, 3, 4
FTP_ACK, FTP_NAK = 128, 129
FTP_ERR_UNKNOWN_COMMAND, FTP_ERR_FILE_NOT_FOUND = 7, 10
_FTP_HDR = struct.Struct("<HBBBBBBI")   # seq, session, opcode, size, req_opcode, burst, pad, offset


def handle_ftp(node, msg, ctx: Ctx) -> None:
    if msg.target_system != node.sysid:   # FTP has no broadcast (MAVProxy targets us)
        return
    raw = bytes(msg.payload)
    if len(raw) < _FTP_HDR.size:
        return
    seq, session, opcode, _size, _req, _burst, _pad, _off = _FTP_HDR.unpack_from(raw)
    if opcode in (FTP_TERMINATE, FTP_RESET):
        op, data = FTP_ACK, b""
    elif opcode in (FTP_LIST, FTP_OPEN_RO):
        op, data = FTP_NAK, bytes([FTP_ERR_FILE_NOT_FOUND])
    else:
        op, data = FTP_NAK, bytes([FTP_ERR_UNKNOWN_COMMAND])
    hdr = _FTP_HDR.pack((seq + 1) & 0xFFFF, session, op, len(data), opcode, 0, 0, 0)
    payload = list((hdr + data).ljust(251, b"\0"))
    node.reply(ctx, mav.MAVLink_file_transfer_protocol_message(0, ctx.sysid, ctx.compid,
                                                                payload))


def handle_ignore(node, msg, ctx: Ctx) -> None:
    """Messages we hear but do not act on (PX4 ignores REQUEST_DATA_STREAM too)."""


def table(mission) -> dict:
    t = {
        "COMMAND_LONG": handle_command,
        "COMMAND_INT": handle_command,
        "HEARTBEAT": handle_heartbeat,
        "PING": handle_ping,
        "TIMESYNC": handle_timesync,
        "SET_MODE": handle_set_mode,
        "MANUAL_CONTROL": handle_manual_control,
        "SET_POSITION_TARGET_LOCAL_NED": handle_local_ned,
        "SET_POSITION_TARGET_GLOBAL_INT": handle_global_int,
        "SET_ATTITUDE_TARGET": handle_attitude_target,
        "FILE_TRANSFER_PROTOCOL": handle_ftp,
        "REQUEST_DATA_STREAM": handle_ignore,
        "SYSTEM_TIME": handle_ignore,
        "COMMAND_ACK": handle_ignore,
    }
    t.update(params_proto.HANDLERS)
    t.update(geo.HANDLERS)
    for name, fn in mission.handlers().items():
        t[name] = (lambda f: lambda node, msg, ctx: f(msg, ctx))(fn)
    return t
