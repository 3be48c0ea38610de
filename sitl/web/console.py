"""The console's model, without any web library: what a browser is sent about a vehicle
(read through `sitl.api.VehicleView` only) and what its requests do.

Every control goes through the code path of its MAVLink counterpart, so the logs, Zenoh
and every GCS see it exactly as if a GCS had sent it:
- a lambda slider and the wind are parameter writes through `params_proto.set_value`
  (the PARAM_SET path: range check, PARAM_VALUE broadcast, STATUSTEXT on refusal);
- motor off / glitch / restore, sensor failures, arm, takeoff, hold, land and RTL are
  commands through `handlers.run_command` (the COMMAND_LONG path: the commands TABLE).
The reply names the MAV_RESULT and carries the STATUSTEXTs sent while handling it.

Frames (JSON objects, ``type`` first): ``hello`` (the vehicles), ``state`` (one vehicle's
read-outs, sampled by the server at <= 30 Hz wall clock), ``geo`` (home, waypoints, fence,
rally; when they change), ``events`` (new vehicle events), ``reply`` (to a request).
Positions in the vehicle's local NED frame [m], angles [rad], sim time [s].
"""
from __future__ import annotations

import collections
import itertools
import json
import math
import re

from pymavlink.dialects.v20 import common as mav

from sitl.api import Event, LandedState, Severity
from sitl.mavlink import commands, handlers, params_proto
from sitl.mavlink.commands import Cmd

N_MOTORS = 4
EVENTS_KEPT = 300        # per vehicle, for a browser that connects later
MAX_TEXT = 200           # [chars] of a request's text fields echoed back
NAN = float("nan")
RESULT_NAMES = {commands.ACCEPTED: "ACCEPTED", commands.TEMP_REJECTED: "TEMPORARILY_REJECTED",
                commands.DENIED: "DENIED", commands.UNSUPPORTED: "UNSUPPORTED",
                commands.FAILED: "FAILED"}
# ArduPilot's SIM_WIND_* names (PX4 has none); issue 13 declares them. Until then the
# parameter path refuses them ("unknown parameter"), and the console shows that.
WIND_SPEED, WIND_DIR = "SIM_WIND_SPD", "SIM_WIND_DIR"
SENSORS = {"gyro": mav.FAILURE_UNIT_SENSOR_GYRO, "accel": mav.FAILURE_UNIT_SENSOR_ACCEL,
           "mag": mav.FAILURE_UNIT_SENSOR_MAG, "baro": mav.FAILURE_UNIT_SENSOR_BARO,
           "gps": mav.FAILURE_UNIT_SENSOR_GPS, "battery": mav.FAILURE_UNIT_SYSTEM_BATTERY,
           "rc": mav.FAILURE_UNIT_SYSTEM_RC_SIGNAL,
           "mavlink": mav.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL}
FAILURE_TYPES = {"ok": mav.FAILURE_TYPE_OK, "off": mav.FAILURE_TYPE_OFF,
                 "stuck": mav.FAILURE_TYPE_STUCK, "garbage": mav.FAILURE_TYPE_GARBAGE,
                 "wrong": mav.FAILURE_TYPE_WRONG, "slow": mav.FAILURE_TYPE_SLOW,
                 "delayed": mav.FAILURE_TYPE_DELAYED,
                 "intermittent": mav.FAILURE_TYPE_INTERMITTENT}
MISSION_TYPE_RALLY = 2
LOCAL_FRAMES = (1, 7, 8, 9)   # MAV_FRAME_LOCAL_*: x, y are metres * 1e4


class BadRequest(Exception):
    """A request the console refuses before anything is done; str() says why."""


def _num(req: dict, key: str) -> float:
    v = req.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise BadRequest(f"'{key}' must be a finite number, got {str(v)[:40]!r}")
    return float(v)


def _motor(req: dict) -> int:
    m = req.get("motor")
    if isinstance(m, bool) or not isinstance(m, int) or not 1 <= m <= N_MOTORS:
        raise BadRequest(f"'motor' must be 1..{N_MOTORS}, got {str(m)[:20]!r}")
    return m


# the numbers of a state frame, in the order `VehicleConsole.state_json` gives them
_STATE_FMT = ('"t":%.3f,"battery":{"v":%.2f,"remaining":%.3f,"a":%.2f},'
              '"pos":[%.3f,%.3f,%.3f],"vel":[%.3f,%.3f,%.3f],"euler":[%.4f,%.4f,%.4f],'
              '"alt":%.2f,"hspeed":%.2f,"vspeed":%.2f,"f_cmd":[%.3f,%.3f,%.3f,%.3f],'
              '"f_act":[%.3f,%.3f,%.3f,%.3f],"lam":[%.3f,%.3f,%.3f,%.3f],'
              '"lam_set":[%.3f,%.3f,%.3f,%.3f],"wind":[%.2f,%.2f,%.2f],"f_max":%.3f')

_STATE_FMT_S = re.sub(r"%\.\df", "%s", _STATE_FMT)
_STATE_DEC = tuple(int(dd) for dd in re.findall(r"%\.(\d)f", _STATE_FMT))


def _js(x) -> str:
    """A bool or an optional number as JSON."""
    return "null" if x is None else ("true" if x is True else "false" if x is False else repr(x))


def _r(x: float, nd: int = 3) -> float | None:
    """Rounded for JSON (NaN is not JSON: null)."""
    return round(x, nd) if math.isfinite(x) else None


class VehicleConsole:
    """One vehicle as the console sees it: its view, its MAVLink node (the entry points)
    and the events kept for browsers."""

    def __init__(self, view, node, speed: float | None):
        self.v, self.node, self.speed = view, node, speed
        self.events: collections.deque[dict] = collections.deque(maxlen=EVENTS_KEPT)
        self._seq = itertools.count(1)
        self._capture: list[str] | None = None
        view.subscribe(self._on_event)
        node.add_text_tap(self._on_text)

    @property
    def sysid(self) -> int:
        return self.v.sysid

    # --- read-outs ----------------------------------------------------------------------
    def _on_event(self, ev: Event) -> None:
        self.events.append({"seq": next(self._seq), "t": ev.t_us / 1e6, "sev": int(ev.severity),
                            "kind": ev.kind, "text": ev.text,
                            "data": {k: v for k, v in ev.data.items()
                                     if isinstance(v, (bool, int, float, str))}})

    def _on_text(self, severity: Severity, text: str) -> None:
        if self._capture is not None:
            self._capture.append(text)

    def events_after(self, seq: int) -> list[dict]:
        return [e for e in self.events if e["seq"] > seq]

    def state(self) -> dict:
        """The read-outs of now (one browser frame), as a dict (`state_json` parsed)."""
        return json.loads(self.state_json())

    def state_json(self) -> str:
        """The read-outs of now as one JSON text. Numbers go through one %-format (3
        decimals; angles 4): a frame is sampled up to 30 times a second per tab, and
        rounding each number in Python cost 5x as much (measured)."""
        v = self.v
        st = v.state
        p = v.params
        bat = v.battery_reading()
        fence_on, breached = v.geofence_status()
        diag = v.diagnosis
        n, e, d = st.pos_ned
        vn, ve, vd = st.v_ned
        nums = (st.t_us / 1e6, bat.voltage, bat.remaining, bat.current, n, e, d, vn, ve, vd,
                *st.euler, -d, math.hypot(vn, ve), -vd, *st.f_cmd, *st.f_actual, *st.lam,
                p["SIM_MOT1_LAMBDA"], p["SIM_MOT2_LAMBDA"], p["SIM_MOT3_LAMBDA"],
                p["SIM_MOT4_LAMBDA"], *v.wind_ned, v.f_max)
        if math.isfinite(sum(nums)):
            body = _STATE_FMT % nums
        else:   # NaN is not JSON: null for those
            body = _STATE_FMT_S % tuple("%.*f" % (dd, x) if math.isfinite(x) else "null"
                                        for x, dd in zip(nums, _STATE_DEC))
        return ('{"type":"state","sysid":%d,"speed":%s,"mode":"%s","armed":%s,"landed":"%s",'
                '"crashed":%s,"crash_reason":%s,"fence":{"on":%s,"breached":%s},'
                '"lam_hat":%s,"lam_sigma":%s,"failures":%s,%s}') % (
            v.sysid, _js(self.speed), v.mode.name, _js(v.armed),
            LandedState(v.landed_state).name, _js(v.crashed),
            json.dumps(v.crash_reason if v.crashed else ""), _js(fence_on), _js(breached),
            "null" if diag is None else json.dumps([round(x, 3) for x in diag.lam_hat]),
            "null" if diag is None else json.dumps([round(x, 3) for x in diag.sigma]),
            json.dumps(list(v.injected_failures())), body)

    def geo(self) -> dict:
        """Home, waypoints, rally points and the fence, local NED [m]."""
        v = self.v
        wps, rally = [], []
        for it in v.mission_items:
            if it.frame in LOCAL_FRAMES:
                ne = (it.x * 1e-4, it.y * 1e-4)
            else:
                n, e, _ = v.home.lla_to_ned(it.x * 1e-7, it.y * 1e-7, v.home.alt_amsl)
                ne = (n, e)
            if it.x == 0 and it.y == 0 and it.frame not in LOCAL_FRAMES:
                continue   # no position (a takeoff "here", a speed change)
            pt = [_r(ne[0], 2), _r(ne[1], 2), it.seq]
            (rally if it.mission_type == MISSION_TYPE_RALLY else wps).append(pt)
        p = v.params
        hn, he, _ = v.home_ned
        return {"type": "geo", "sysid": v.sysid, "home": [_r(hn, 2), _r(he, 2)],
                "waypoints": wps, "rally": rally, "current": v.mission_current,
                "fence_r": _r(p["GF_MAX_HOR_DIST"], 2), "fence_h": _r(p["GF_MAX_VER_DIST"], 2)}

    # --- requests -----------------------------------------------------------------------
    def _param(self, name: str, value: float) -> tuple[bool, str]:
        err = params_proto.set_value(self.node, name, mav.MAV_PARAM_TYPE_REAL32, value)
        if err:
            return False, f"{name} = {value:g} refused: {err}"
        return True, f"{name} = {self.v.params[name]:g}"

    def _command(self, what: str, command: int, *p: float) -> tuple[bool, str]:
        p = tuple(p) + (NAN,) * (7 - len(p))
        c = Cmd(command, (0.0,) + p, False, 0, None)
        result = handlers.run_command(self.node, c)
        name = RESULT_NAMES.get(result, str(result))
        return result == commands.ACCEPTED, f"{what}: {name}"

    def request(self, req: dict) -> tuple[bool, str]:
        """Do one control request; (accepted, what happened). Raises BadRequest for a
        malformed one (then nothing was done)."""
        op = req.get("op")
        fn = _OPS.get(op) if isinstance(op, str) else None
        if fn is None:
            raise BadRequest(f"unknown request {str(op)[:40]!r}")
        self._capture = []
        try:
            ok, text = fn(self, req)
            said = self._capture
        finally:
            self._capture = None
        said = [t[:MAX_TEXT] for t in dict.fromkeys(said) if t not in text]
        if said:
            text += " - " + "; ".join(said)
        return ok, text

    def _lambda(self, req):
        m = _motor(req)
        return self._param(f"SIM_MOT{m}_LAMBDA", _num(req, "value"))

    def _motor_fail(self, req, ftype: int, what: str, duration_s: float = 0.0):
        m = _motor(req)
        return self._command(f"motor {m} {what}", mav.MAV_CMD_INJECT_FAILURE,
                             commands.FAILURE_UNIT_MOTOR, ftype, m, NAN, duration_s)

    def _glitch(self, req):
        dur = _num(req, "duration")
        return self._motor_fail(req, commands.FAILURE_OFF, f"glitch {dur:g} s", dur)

    def _sensor(self, req):
        unit, kind = req.get("sensor"), req.get("failure")
        if unit not in SENSORS:
            raise BadRequest(f"'sensor' must be one of {', '.join(SENSORS)}")
        if kind not in FAILURE_TYPES:
            raise BadRequest(f"'failure' must be one of {', '.join(FAILURE_TYPES)}")
        return self._command(f"{unit} {kind}", mav.MAV_CMD_INJECT_FAILURE, SENSORS[unit],
                             FAILURE_TYPES[kind], 0)

    def _wind(self, req):
        speed, direction = _num(req, "speed"), _num(req, "dir")
        ok1, t1 = self._param(WIND_SPEED, speed)
        if not ok1:
            return ok1, t1
        ok2, t2 = self._param(WIND_DIR, direction)
        return ok2, f"{t1}, {t2}"

    def _takeoff(self, req):
        alt = NAN
        if req.get("alt") is not None:
            rel = _num(req, "alt")
            if not rel > 0:
                raise BadRequest(f"takeoff altitude must be > 0 m, got {rel:g}")
            alt = self.v.home.alt_amsl + rel   # AMSL in param7, as QGroundControl sends it
        return self._command("takeoff", mav.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN,
                             NAN, alt)


def _hold(vc: VehicleConsole, req):
    # as QGroundControl's "Hold": DO_SET_MODE AUTO.LOITER
    return vc._command("hold", mav.MAV_CMD_DO_SET_MODE,
                       mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 3)


_OPS = {
    "lambda": VehicleConsole._lambda,
    "motor_off": lambda vc, r: vc._motor_fail(r, commands.FAILURE_OFF, "off"),
    "motor_ok": lambda vc, r: vc._motor_fail(r, commands.FAILURE_OK, "restored"),
    "glitch": VehicleConsole._glitch,
    "sensor": VehicleConsole._sensor,
    "wind": VehicleConsole._wind,
    "arm": lambda vc, r: vc._command("arm", mav.MAV_CMD_COMPONENT_ARM_DISARM, 1),
    "disarm": lambda vc, r: vc._command("disarm", mav.MAV_CMD_COMPONENT_ARM_DISARM, 0),
    "takeoff": VehicleConsole._takeoff,
    "hold": _hold,
    "land": lambda vc, r: vc._command("land", mav.MAV_CMD_NAV_LAND),
    "rtl": lambda vc, r: vc._command("RTL", mav.MAV_CMD_NAV_RETURN_TO_LAUNCH),
}
OPS = tuple(_OPS)
