"""The shell's commands (`sitl.mavlink.shell`), with PX4's syntax and output shape:
``help``, ``ver``, ``param``, ``failure``, ``commander``, ``listener``, ``top`` and
``sitl`` (what is particular to this emulator). Each is ``fn(shell, session, args) ->
output text``; bad arguments give the command's usage.
"""
from __future__ import annotations

import fnmatch
import math
import os
import time

from pymavlink.dialects.v20 import common as mav

from sitl.api import Mode
from sitl.mavlink import commands, params_proto
from sitl.telemetry import ulog_logger, ulog_topics

MODES = {"manual": Mode.MANUAL, "altctl": Mode.ALTCTL, "posctl": Mode.POSCTL,
         "stabilized": Mode.STABILIZED, "offboard": Mode.OFFBOARD,
         "auto:mission": Mode.MISSION, "auto:loiter": Mode.HOLD, "auto:rtl": Mode.RTL,
         "auto:takeoff": Mode.TAKEOFF, "auto:land": Mode.LAND}
FAILURE_UNITS = ("gyro", "accel", "mag", "baro", "gps", "optical_flow", "vio",
                 "distance_sensor", "airspeed", "battery", "motor", "servo", "avoidance",
                 "rc_signal", "mavlink_signal")
FAILURE_TYPES = {"ok": commands.FAILURE_OK, "off": commands.FAILURE_OFF,
                 "wrong": commands.FAILURE_WRONG}
FAILURE_ALL_TYPES = ("ok", "off", "stuck", "garbage", "wrong", "slow", "delayed",
                     "intermittent")

USAGE = {
    "param": ("Usage: param <command> [arguments...]\n Commands:\n"
              "   show          Show parameter values\n"
              "     [<filter>]  Filter by param name (wildcard at end allowed, eg. sys_*)\n"
              "   set           Set parameter to a value\n"
              "     <param_name> <value>\n"
              "   reset         Reset a parameter to its default\n"
              "     <param_name>\n"),
    "failure": ("Usage: failure [arguments...]\n"
                "   help          Show this help text\n"
                f"   {'|'.join(FAILURE_UNITS)}\n"
                f"     {'|'.join(FAILURE_ALL_TYPES)}\n"
                "     [-i <val>]  sensor instance (0=all)\n"
                "                 default: 0\n"
                "     [-l <val>]  sitl: effectiveness 0..1 for 'motor wrong'\n"),
    "commander": ("Usage: commander <command> [arguments...]\n Commands:\n"
                  "   arm\n     [-f]        Force arming (do not run preflight checks)\n"
                  "   disarm\n     [-f]        Force disarming (disarm in air)\n"
                  "   takeoff\n   land\n"
                  "   mode          Change flight mode\n"
                  f"     {'|'.join(MODES)}\n"),
    "listener": ("Usage: listener <topic_name> [arguments...]\n"
                 "     <topic_name> uORB topic name\n"
                 "     [-i <val>]  Topic instance\n                 default: 0\n"
                 "     [-n <val>]  Number of messages\n                 default: 1\n"),
    "ver": ("Usage: ver <command> [arguments...]\n Commands:\n"
            "   hw            Hardware architecture\n   mcu           MCU info\n"
            "   git           git version information\n"
            "   gcc           Toolchain information\n"
            "   all           Print all versions\n"),
    "sitl": ("Usage: sitl [status]\n   status        motor effectiveness (Lambda), thrust, "
             "wind, the estimator's lambda_hat, speed factor\n"),
}


def _help(sh, s, args) -> str:
    names = sorted(COMMANDS)
    return "Builtin Apps:\n" + "".join(f"  {n}\n" for n in names)


def _ver(sh, s, args) -> str:
    info = ulog_logger.info_messages(sh.node.vehicle)
    rel = info["ver_sw_release"]
    lines = {
        "hw": f"HW arch: {info['ver_hw']}\n",
        "git": (f"PX4 git-hash: {info['ver_sw']}\n"
                f"PX4 version: {rel >> 24}.{(rel >> 16) & 0xFF}.{(rel >> 8) & 0xFF} "
                f"{rel & 0xFF} ({rel})\n"),
        "mcu": f"MCU: {info['sys_mcu']}\n",
        "gcc": f"Toolchain: {info['sys_toolchain']}, {info['sys_toolchain_ver']}\n",
    }
    if len(args) != 1 or args[0] not in list(lines) + ["all"]:
        return USAGE["ver"]
    if args[0] != "all":
        return lines[args[0]]
    return (lines["hw"] + lines["git"] + f"OS: {info['sys_os_name']}\n" + lines["gcc"]
            + f"PX4GUID: {info['sys_uuid']}\n" + lines["mcu"]
            + f"sitl: {info['sitl_version']}\n")


def _fmt_param(store, name) -> str:
    p = store.decl(name)
    v = store[name]
    val = f"{int(v)}" if p.kind == "int" else f"{float(v):.4f}"
    mark = "+" if name in store.changed else " "
    i = store.index(name)
    return f"x {mark} {name} [{i},{i}] : {val}\n"


def _param(sh, s, args) -> str:
    store = sh.node.vehicle.params
    if not args:
        return USAGE["param"]
    cmd = args[0]
    if cmd == "show" and len(args) <= 2:
        pat = args[1].upper() if len(args) == 2 else "*"
        names = [p.name for p in store.decls if fnmatch.fnmatchcase(p.name, pat)]
        return ("Symbols: x = used, + = saved, * = unsaved\n"
                + "".join(_fmt_param(store, n) for n in names)
                + f"\n {len(store)}/{len(store)} parameters used.\n")
    if cmd in ("set", "reset") and len(args) == (3 if cmd == "set" else 2):
        name = args[1]
        p = store.decl(name)
        if p is None:
            return f"ERROR [param] Parameter {name} not found.\n"
        old = store[name]
        if cmd == "reset":
            value = p.default
        else:
            try:
                num = float(args[2])
                value = p.coerce(int(num) if p.kind == "int" and num == int(num) else num)
            except (ValueError, OverflowError) as e:
                return f"ERROR [param] {name}: {e}\n"
        err = params_proto.apply(sh.node, name, value)
        if err:
            return f"ERROR [param] {err}\n"
        fmt = (lambda x: f"{int(x)}") if p.kind == "int" else (lambda x: f"{float(x):.4f}")
        return f"  {name}: curr: {fmt(old)} -> new: {fmt(store[name])}\n"
    return USAGE["param"]


def _opts(args: list[str], names: str) -> dict | None:
    """``-x value`` options (names: the letters allowed); None on anything else."""
    out, i = {}, 0
    while i < len(args):
        a = args[i]
        if len(a) != 2 or a[0] != "-" or a[1] not in names or i + 1 >= len(args):
            return None
        out[a[1]] = args[i + 1]
        i += 2
    return out


def _failure(sh, s, args) -> str:
    if len(args) < 2 or args[0] not in FAILURE_UNITS or args[1] not in FAILURE_ALL_TYPES:
        return USAGE["failure"]
    o = _opts(args[2:], "il")
    if o is None:
        return USAGE["failure"]
    try:
        inst = int(o.get("i", "0"))
        lam = float(o.get("l", "nan"))
    except ValueError:
        return USAGE["failure"]
    if args[0] != "motor" or args[1] not in FAILURE_TYPES:
        return f"ERROR [failure] {args[0]} {args[1]}: not supported by this vehicle\n"
    # the same path as MAV_CMD_INJECT_FAILURE: its handler, its checks, its refusals
    p = (0.0, float(commands.FAILURE_UNIT_MOTOR), float(FAILURE_TYPES[args[1]]), float(inst),
         lam, 0.0, 0.0, 0.0)
    c = commands.Cmd(mav.MAV_CMD_INJECT_FAILURE, p, False, 0, s.ctx)
    try:
        r = commands.TABLE[mav.MAV_CMD_INJECT_FAILURE](sh.node, c)
    except commands.Denied as e:
        return f"ERROR [failure] {e}\n"
    if r != commands.ACCEPTED:
        return "ERROR [failure] command denied (SYS_FAILURE_EN?)\n" if r == commands.DENIED \
            else "ERROR [failure] not supported\n"
    return ""


def _commander(sh, s, args) -> str:
    v = sh.node.vehicle
    if not args:
        return USAGE["commander"]
    cmd, rest = args[0], args[1:]
    if cmd in ("arm", "disarm") and rest in ([], ["-f"]):
        force = rest == ["-f"]
        r = v.arm(force=force) if cmd == "arm" else v.disarm(force=force)
    elif cmd == "takeoff" and not rest:
        r = v.takeoff()
    elif cmd == "land" and not rest:
        r = v.land()
    elif cmd == "mode" and len(rest) == 1:
        mode = MODES.get(rest[0])
        if mode is None:
            return f"ERROR [commander] Unsupported mode: {rest[0]}\n" + USAGE["commander"]
        r = v.set_mode(mode)
    else:
        return USAGE["commander"]
    return "" if r.ok else f"ERROR [commander] {cmd} denied: {r.reason}\n"


def _value(x) -> str:
    if isinstance(x, bool):
        return "True" if x else "False"
    if isinstance(x, float):
        return f"{x:.5f}" if math.isfinite(x) or math.isnan(x) else str(x)
    return str(x)


class _Listener:
    """One `listener TOPIC -n N` in progress: N samples at the topic's rate (sim time)."""

    def __init__(self, name: str, n: int, t_us: int):
        self.topic, self.hz, self.build = ulog_topics.BY_NAME[name]
        self.left = n
        self.period_us = int(1e6 / (self.hz or 1))
        self.next_us = t_us
        self.s = ulog_topics.Sampler(0)

    def step(self, sh, t_us: int) -> str:
        self.left -= 1
        self.next_us = t_us + self.period_us
        v = sh.node.vehicle
        self.s.t = t_us
        vals = self.build(v, self.s)
        if vals is None:
            self.left = 0
            return "never published\n"
        name = self.topic.name
        out = [f"\nTOPIC: {name}\n {name}\n"]
        it = iter(vals)
        for typ, field in self.topic.fields:
            _, _, rest = typ.partition("[")
            if rest:
                xs = [next(it) for _ in range(int(rest[:-1]))]
                out.append(f"    {field}: [{', '.join(_value(x) for x in xs)}]\n")
            else:
                x = next(it)
                if field == "timestamp":
                    out.append(f"    timestamp: {x}  ({(t_us - x) * 1e-6:.6f} seconds ago)\n")
                else:
                    out.append(f"    {field}: {_value(x)}\n")
        return "".join(out)


def _listener(sh, s, args) -> str:
    if not args or args[0].startswith("-"):
        return USAGE["listener"]
    o = _opts(args[1:], "in")
    if o is None:
        return USAGE["listener"]
    try:
        n, inst = int(o.get("n", "1")), int(o.get("i", "0"))
    except ValueError:
        return USAGE["listener"]
    if args[0] not in ulog_topics.BY_NAME:
        return f"ERROR [listener] Topic {args[0]} did not match any topics\n"
    if inst != 0:
        return f"ERROR [listener] Topic {args[0]} {inst} never published\n"
    if not 1 <= n <= 1000:
        return USAGE["listener"]
    job = _Listener(args[0], n, sh.node.vehicle.t_us)
    out = job.step(sh, sh.node.vehicle.t_us)
    if job.left > 0:
        s.jobs.append(job)
    return out


def _top(sh, s, args) -> str:
    if args not in ([], ["once"]):
        return "Usage: top [once]\n"
    wall = max(1e-9, time.monotonic() - sh.wall0)
    cpu = time.process_time() - sh.cpu0
    sim = (sh.node.vehicle.t_us - sh.sim0) * 1e-6
    load = 100.0 * cpu / wall
    speed = sh.clock_describe() if sh.clock_describe else "unknown"
    lg = sh.node.logs
    served = (f"log download: {lg.sent_bytes / 1e6:.2f} MB served, "
              f"{lg.sent_bytes / lg.busy_s / 1e6:.2f} MB/s while a request was open\n"
              if lg.busy_s > 0 else "")
    return (f"Processes: 1 total, 1 running, 0 sleeping\n"
            f"CPU usage: {load:.2f}% tasks, 0.00% sched, {max(0.0, 100.0 - load):.2f}% idle\n"
            f"Uptime: {wall:.3f}s total, sim time {sim:.3f}s (x{sim / wall:.2f}, "
            f"speed {speed})\n\n"
            " PID COMMAND                   CPU(ms) CPU(%)  STATE\n"
            f"{os.getpid():4d} sitl                      {int(cpu * 1000):7d} "
            f"{load:6.2f}  running\n" + served)


def _sitl(sh, s, args) -> str:
    if args not in ([], ["status"]):
        return USAGE["sitl"]
    v = sh.node.vehicle
    st = v.state

    def row(xs):
        return " ".join(f"{x:8.3f}" for x in xs)
    d = v.diagnosis
    speed = sh.clock_describe() if sh.clock_describe else "unknown"
    return (f"sitl vehicle {v.sysid}: mode {v.mode.name}, {'armed' if v.armed else 'disarmed'}, "
            f"sim time {v.t_us * 1e-6:.3f} s, speed {speed}\n"
            f"  lambda      {row(st.lam)}\n"
            f"  f_cmd [N]   {row(st.f_cmd)}\n"
            f"  f_act [N]   {row(st.f_actual)}\n"
            f"  wind_ned [m/s] {row(v.wind_ned)}\n"
            + (f"  lambda_hat  {row(d.lam_hat)}  (sigma {row(d.sigma)})\n" if d is not None
               else "  lambda_hat  (no motor estimator)\n"))


COMMANDS = {"help": _help, "ver": _ver, "param": _param, "failure": _failure,
            "commander": _commander, "listener": _listener, "top": _top, "sitl": _sitl}
