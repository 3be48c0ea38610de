"""MAV_CMD_SIM_GRANT (MAV_CMD_USER_1): the MAVLink side of lockstep (sitl/lockstep.py).

COMMAND_LONG param1 = run until this sim time [ms since boot, integer-valued; float32 is
exact to 16 777 216 ms = 4.6 h]. Answers: COMMAND_ACK IN_PROGRESS at once (the dispatcher's
one ACK), then COMMAND_ACK ACCEPTED with result_param2 = the sim time reached [ms] when the
run is there (at once for a time already passed: a barrier). DENIED when the emulator does
not run in lockstep (`sitl run --lockstep`) or param1 is not a time.
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mav

from sitl.api import Severity
from sitl.lockstep import MAV_CMD_SIM_GRANT

IN_PROGRESS = mav.MAV_RESULT_IN_PROGRESS
DENIED = mav.MAV_RESULT_DENIED
MAX_MS = 1 << 24            # [ms] float32 holds every integer below this


def ack_reached(node, ctx, t_us: int):
    """The final COMMAND_ACK of a grant: ACCEPTED, result_param2 = t_us in ms."""
    return mav.MAVLink_command_ack_message(MAV_CMD_SIM_GRANT, mav.MAV_RESULT_ACCEPTED, 100,
                                           int(t_us // 1000), ctx.sysid, ctx.compid)


def _denied(node, why: str) -> int:
    # as the dispatcher does for commands.Denied (not imported: commands imports us)
    node.statustext(Severity.WARNING, f"Command {MAV_CMD_SIM_GRANT} denied: {why}")
    return DENIED


def cmd_sim_grant(node, c) -> int:
    gate = node.lockstep
    if gate is None:
        return _denied(node, "not in lockstep (start the emulator with sitl run --lockstep)")
    ms = c.p[1]
    if not (math.isfinite(ms) and 0 <= ms < MAX_MS):
        return _denied(node, f"param1 (sim time [ms]) must be 0..{MAX_MS - 1}, got {ms}")
    ctx = c.ctx
    node.flush_echoes()   # every answer to what came before the grant goes out before it
    until_us = int(round(ms)) * 1000

    def reached(t_us: int) -> None:
        node.reply(ctx, ack_reached(node, ctx, t_us))
    if gate.grant(until_us, node.vehicle.t_us, reached):
        c.after.append(ack_reached(node, ctx, node.vehicle.t_us))
    return IN_PROGRESS
