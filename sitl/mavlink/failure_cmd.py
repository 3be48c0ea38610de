"""MAV_CMD_INJECT_FAILURE as PX4 takes it (SYS_FAILURE_EN = 1): param1 unit, param2 type,
param3 instance (0: all), param4 the motor's lambda for MOTOR WRONG (a sitl extension) or
the GPS WRONG offset [m] (default 20 m north), param5 duration [s sim] (a sitl extension:
the vehicle clears the failure after that long; NaN / 0: until cleared). The units and
the types each takes are `sitl.failures.TYPES`; another unit or type -> UNSUPPORTED, a
NaN or an instance out of range -> DENIED, and nothing changes on a refusal."""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mav

from sitl import failures as fl
from sitl.api import Severity

MAX_FAILURE_S = 3600.0      # [s sim] longest timed failure (param5)


def inject(node, c, denied: type[Exception]) -> int:
    """The handler body (`commands.cmd_inject_failure`); ``denied``: the exception that
    makes the dispatcher answer DENIED with its text."""
    unit = c.finite(1, "failure unit")
    ftype = c.finite(2, "failure type")
    inst = c.opt(3, "instance", zero_is_default=False) or 0.0
    v = node.vehicle
    if int(v.params["SYS_FAILURE_EN"]) != 1:
        node.statustext(Severity.WARNING, "Failure injection disabled (SYS_FAILURE_EN = 0)")
        return mav.MAV_RESULT_DENIED
    if unit != int(unit) or ftype != int(ftype) or not fl.supported(int(unit), int(ftype)):
        return mav.MAV_RESULT_UNSUPPORTED
    unit, ftype = int(unit), int(ftype)
    n = fl.INSTANCES[unit]
    if inst != int(inst) or not 0 <= inst <= n:
        raise denied(f"param3 (instance) must be 0 (all) or 1..{n}, got {inst:g}")
    duration_s = c.opt(5, "duration") or 0.0
    if not 0.0 <= duration_s <= MAX_FAILURE_S:
        raise denied(f"param5 (duration) must be in [0, {MAX_FAILURE_S:g}] s, got {duration_s:g}")
    if unit == fl.MOTOR:
        return _motor(v, c, ftype, int(inst), duration_s, denied)
    value = 0.0
    if ftype == fl.WRONG:
        value = c.opt(4, "offset") or fl.GPS_WRONG_M
        if not -1000.0 <= value <= 1000.0:
            raise denied(f"param4 (offset) must be in [-1000, 1000] m, got {value:g}")
    v.inject_failure(unit, ftype, value, duration_s)
    return mav.MAV_RESULT_ACCEPTED


def _motor(v, c, ftype: int, inst: int, duration_s: float, denied) -> int:
    if ftype == fl.OK:
        lam = 1.0
    elif ftype == fl.OFF:
        lam = 0.0
    else:
        lam = c.finite(4, "lambda")
        if not 0.0 <= lam <= 1.0:
            raise denied(f"param4 (lambda) must be in [0, 1], got {lam:g}")
    for i in range(1, 5) if inst == 0 else (inst,):
        err = v.set_fault(i, lam, 0.0 if ftype == fl.OK else duration_s)
        if err:
            raise denied(err)
    return mav.MAV_RESULT_ACCEPTED


def heard_while_deaf(msg) -> bool:
    """What a vehicle with a MAVLINK_SIGNAL failure still takes: INJECT_FAILURE itself (a
    sitl choice, so a test can clear it; param5 ends it too)."""
    return (msg.get_type() in ("COMMAND_LONG", "COMMAND_INT")
            and msg.command == mav.MAV_CMD_INJECT_FAILURE)
