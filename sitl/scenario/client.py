"""The MAVLink client side of scenarios: what a user's pymavlink script does with a PX4
vehicle (mode setting with DO_SET_MODE, params, MISSION_REQUEST_INT uploads, commands with
ACK and retry), plus a telemetry recorder and waits on predicates in the vehicle's sim time
(from time_boot_ms).

Frames: LOCAL_POSITION_NED (north, east, down [m] from home), angles [rad] inside, sim time
``t`` [s] since vehicle boot.
"""
from __future__ import annotations

import math
import os
import select
import struct
import time
from dataclasses import dataclass, field
from typing import Callable

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

mavlink = mavutil.mavlink

# PX4 custom mode (main, sub) per mode name (MAVLINK.md table).
PX4_MODES = {"MANUAL": (1, 0), "ALTCTL": (2, 0), "POSCTL": (3, 0), "STABILIZED": (7, 0),
             "TAKEOFF": (4, 2), "HOLD": (4, 3), "MISSION": (4, 4), "RTL": (4, 5),
             "LAND": (4, 6), "OFFBOARD": (6, 0)}
_BY_CUSTOM = {(m << 16) | (s << 24): n for n, (m, s) in PX4_MODES.items()}
EARTH_R = 6371000.0  # [m] (PX4's map projection radius)
RESULT_NAMES = {0: "ACCEPTED", 1: "TEMPORARILY_REJECTED", 2: "DENIED", 3: "UNSUPPORTED",
                4: "FAILED", 5: "IN_PROGRESS", 6: "CANCELLED"}


class LinkError(Exception):
    """The vehicle did not answer (no telemetry, no ACK after retries)."""


def mode_name(custom_mode: int) -> str:
    name = _BY_CUSTOM.get(custom_mode)
    if name is None and (custom_mode >> 16) & 0xFF == 4 and custom_mode >> 24 == 0:
        return "HOLD"
    return name or f"UNKNOWN({custom_mode})"


def ned_to_latlon(lat0: float, lon0: float, n: float, e: float) -> tuple[float, float]:
    """Azimuthal equidistant projection around (lat0, lon0) [deg] (as PX4 does)."""
    la0, lo0 = math.radians(lat0), math.radians(lon0)
    x, y = n / EARTH_R, e / EARTH_R
    c = math.hypot(x, y)
    if c < 1e-12:
        return lat0, lon0
    sc, cc = math.sin(c), math.cos(c)
    lat = math.asin(cc * math.sin(la0) + x * sc * math.cos(la0) / c)
    lon = lo0 + math.atan2(y * sc, c * math.cos(la0) * cc - x * math.sin(la0) * sc)
    return math.degrees(lat), math.degrees(lon)


def latlon_to_ne(lat0: float, lon0: float, lat: float, lon: float) -> tuple[float, float]:
    """Inverse of `ned_to_latlon` [m]."""
    la0, lo0, la, lo = map(math.radians, (lat0, lon0, lat, lon))
    cos_c = math.sin(la0) * math.sin(la) + math.cos(la0) * math.cos(la) * math.cos(lo - lo0)
    cos_c = max(-1.0, min(1.0, cos_c))
    c = math.acos(cos_c)
    k = c / math.sin(c) if c > 1e-12 else 1.0
    n = k * (math.cos(la0) * math.sin(la) - math.sin(la0) * math.cos(la) * math.cos(lo - lo0))
    e = k * math.cos(la) * math.sin(lo - lo0)
    return n * EARTH_R, e * EARTH_R


@dataclass
class Telemetry:
    """What the client has heard, as time series in sim time [s]."""

    pos: list = field(default_factory=list)     # (t, n, e, d, vn, ve, vd)  LOCAL_POSITION_NED
    att: list = field(default_factory=list)     # (t, roll, pitch, yaw) [rad]  ATTITUDE
    events: list = field(default_factory=list)  # (t, kind, text)
    texts: list = field(default_factory=list)   # (t, severity, text)  STATUSTEXT


class VehicleClient:
    """A pymavlink connection to one vehicle's API link (instance i: we listen on
    127.0.0.1:14540+i, the vehicle sends there from 14580+i)."""

    def __init__(self, port: int, sysid: int, source_system: int = 245,
                 source_component: int = 190):
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", dialect="common",
                                               source_system=source_system,
                                               source_component=source_component)
        self.sock = self.conn.port
        self.sysid = sysid
        self.t = 0.0                  # [s sim] latest time_boot seen
        self.t_real_last_rx = time.monotonic()
        self.armed = False
        self.custom_mode = 0
        self.mode = "UNKNOWN"
        self.heartbeats = 0
        self.landed_state = 0
        self.was_in_air = False
        self.landed_after_air = False
        self.n = self.e = self.d = 0.0
        self.vn = self.ve = self.vd = 0.0
        self.roll = self.pitch = self.yaw = 0.0
        self.lat = self.lon = None
        self.home: tuple[float, float, float] | None = None  # lat, lon [deg], alt AMSL [m]
        # Home in the local frame [m]: the local frame's origin stays at the spawn point,
        # home moves to wherever the vehicle is armed (as PX4).
        self.home_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.mission_seq = -1
        self.mission_state = 0
        self.mission_total = 0
        self.reached: dict[int, float] = {}  # seq -> t
        self.crashed_t: float | None = None
        self.tel = Telemetry()
        self._acks: dict[int, list[int]] = {}
        self._params: dict[str, tuple[float, int]] = {}
        self._mission_requests: list[int] = []
        self._mission_ack: int | None = None
        self.alive: Callable[[], bool] = lambda: True  # the runner plugs in the process check
        self.abort: Callable[[], str | None] = lambda: None  # a reason to stop waiting
        self._hb_sent_t = -1.0

    # ---- receive ----------------------------------------------------------------------
    def close(self) -> None:
        try:
            self.conn.close()
        except OSError:
            pass

    def pump(self, wait: float = 0.0) -> int:
        """Handle every datagram waiting; block up to ``wait`` [s real] for the first.
        Also sends our GCS HEARTBEAT once per second of SIM time, as a ground station
        running at the vehicle's pace would (link-loss failsafes count in sim time)."""
        if self.heartbeats and self.t - self._hb_sent_t >= 1.0:
            self._hb_sent_t = self.t
            self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                         0, 0, mavlink.MAV_STATE_ACTIVE)
        n = 0
        if wait > 0:
            r, _, _ = select.select([self.sock], [], [], wait)
            if not r:
                return 0
        while True:
            m = self.conn.recv_msg()
            if m is None:
                return n
            n += 1
            self._handle(m)

    def _handle(self, m) -> None:
        if m.get_srcSystem() != self.sysid:
            return
        self.t_real_last_rx = time.monotonic()
        tp = m.get_type()
        tb = getattr(m, "time_boot_ms", None)
        if tb is not None and tb / 1000.0 > self.t:
            self.t = tb / 1000.0
        ev = self.tel.events
        if tp == "HEARTBEAT":
            if m.get_srcComponent() != 1:
                return
            self.heartbeats += 1
            armed = bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
            if armed != self.armed:
                ev.append((self.t, "armed" if armed else "disarmed", ""))
                if not armed and self.was_in_air and -self.d < 0.5:
                    self.landed_after_air = True  # disarmed on the ground (not a kill aloft)
            self.armed = armed
            mode = mode_name(m.custom_mode)
            if mode != self.mode:
                ev.append((self.t, "mode", mode))
            self.custom_mode, self.mode = m.custom_mode, mode
        elif tp == "LOCAL_POSITION_NED":
            self.n, self.e, self.d = m.x, m.y, m.z
            self.vn, self.ve, self.vd = m.vx, m.vy, m.vz
            self.tel.pos.append((self.t, m.x, m.y, m.z, m.vx, m.vy, m.vz))
        elif tp == "ATTITUDE":
            self.roll, self.pitch, self.yaw = m.roll, m.pitch, m.yaw
            self.tel.att.append((self.t, m.roll, m.pitch, m.yaw))
        elif tp == "GLOBAL_POSITION_INT":
            self.lat, self.lon = m.lat / 1e7, m.lon / 1e7
        elif tp == "EXTENDED_SYS_STATE":
            ls = m.landed_state
            if ls != self.landed_state:
                ev.append((self.t, "landed_state", str(ls)))
            if ls in (2, 3, 4):
                self.was_in_air = True
            elif ls == 1 and self.was_in_air:
                self.landed_after_air = True
            self.landed_state = ls
        elif tp == "HOME_POSITION":
            self.home = (m.latitude / 1e7, m.longitude / 1e7, m.altitude / 1000.0)
            self.home_ned = (m.x, m.y, m.z)
        elif tp == "MISSION_CURRENT":
            self.mission_seq = m.seq
            st = getattr(m, "mission_state", 0) or 0
            if st != self.mission_state and st:
                ev.append((self.t, "mission_state", str(st)))
            self.mission_state = st
            self.mission_total = getattr(m, "total", 0) or 0
        elif tp == "MISSION_ITEM_REACHED":
            if m.seq not in self.reached:
                self.reached[m.seq] = self.t
                ev.append((self.t, "mission_item_reached", str(m.seq)))
        elif tp == "COMMAND_ACK":
            self._acks.setdefault(m.command, []).append(m.result)
        elif tp == "PARAM_VALUE":
            self._params[m.param_id] = (m.param_value, m.param_type)
        elif tp in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            if getattr(m, "mission_type", 0) == 0:
                self._mission_requests.append(m.seq)
        elif tp == "MISSION_ACK":
            if getattr(m, "mission_type", 0) == 0:
                self._mission_ack = m.type
        elif tp == "STATUSTEXT":
            text = m.text if isinstance(m.text, str) else m.text.decode(errors="replace")
            text = text.rstrip("\x00")
            self.tel.texts.append((self.t, m.severity, text))
            ev.append((self.t, "statustext", text))
            if "crash" in text.lower() and self.crashed_t is None:
                self.crashed_t = self.t

    # ---- waiting ----------------------------------------------------------------------
    def wait_until(self, pred: Callable[[], bool], timeout_sim: float | None = None,
                   timeout_real: float = 30.0, on_pump: Callable[[], None] | None = None) -> bool:
        """Pump until ``pred()``; False when ``timeout_sim`` [s sim] passes first. Raises
        LinkError when no message arrives for ``timeout_real`` [s wall time]: the vehicle
        is gone or stalled."""
        t_end = None if timeout_sim is None else self.t + timeout_sim
        while True:
            if on_pump is not None:
                on_pump()
            if pred():
                return True
            if t_end is not None and self.t >= t_end:
                return False
            self.pump(0.05)
            why = self.abort()
            if why:
                raise LinkError(why)
            if time.monotonic() - self.t_real_last_rx > 0.5 and not self.alive():
                raise LinkError("the emulator process exited")
            if time.monotonic() - self.t_real_last_rx > timeout_real:
                raise LinkError(f"no telemetry for {timeout_real:.0f} s (wall time)")

    def connect(self, timeout_real: float = 30.0) -> None:
        """Wait for the vehicle's heartbeat and position, then request HOME_POSITION."""
        t0 = time.monotonic()
        while self.heartbeats == 0 or self.lat is None:
            self.pump(0.1)
            if not self.alive():
                raise LinkError("the emulator process exited before its first HEARTBEAT")
            if time.monotonic() - t0 > timeout_real:
                raise LinkError(f"no HEARTBEAT/GLOBAL_POSITION_INT from sysid {self.sysid} "
                                f"within {timeout_real:.0f} s")
        # HOME_POSITION also streams (0.5 Hz): ask once, then take whichever comes first.
        self.conn.mav.command_long_send(self.sysid, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
                                        mavlink.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0)
        if not self.wait_until(lambda: self.home is not None, timeout_sim=10.0):
            raise LinkError("no HOME_POSITION from the vehicle")

    STATE_MSGS = ("LOCAL_POSITION_NED", "ATTITUDE", "GLOBAL_POSITION_INT")
    # Streams this client never reads: stopped so neither side spends time on them.
    UNUSED_MSGS = ("ATTITUDE_QUATERNION", "SERVO_OUTPUT_RAW", "ACTUATOR_OUTPUT_STATUS",
                   "HIGHRES_IMU", "VFR_HUD", "GPS_RAW_INT", "SCALED_PRESSURE",
                   "BATTERY_STATUS", "SYS_STATUS", "SYSTEM_TIME")

    def set_rates(self, hz: float) -> None:
        """Ask for the state messages at ``hz`` and stop the unused ones
        (SET_MESSAGE_INTERVAL, interval -1 = stop)."""
        cmd = mavlink.MAV_CMD_SET_MESSAGE_INTERVAL
        self._acks.pop(cmd, None)
        sent = 0
        for name in self.STATE_MSGS + self.UNUSED_MSGS:  # pipelined: one round trip in all
            mid = getattr(mavlink, f"MAVLINK_MSG_ID_{name}", None)
            if mid is not None:
                interval = 1e6 / hz if name in self.STATE_MSGS else -1
                self.conn.mav.command_long_send(self.sysid, 1, cmd, 0, mid, interval,
                                                0, 0, 0, 0, 0)
                sent += 1
        t0 = time.monotonic()
        while len(self._acks.get(cmd, ())) < sent and time.monotonic() - t0 < 1.0:
            self.pump(0.02)

    # ---- commands ---------------------------------------------------------------------
    def command(self, cmd: int, p1=0.0, p2=0.0, p3=0.0, p4=0.0, p5=0.0, p6=0.0, p7=0.0,
                check: bool = True, retries: int = 3) -> int:
        """COMMAND_LONG with retransmission every 0.5 s (wall) until its ACK; returns the
        MAV_RESULT. ``check``: raise LinkError unless ACCEPTED."""
        return self._cmd(lambda conf: self.conn.mav.command_long_send(
            self.sysid, 1, cmd, conf, p1, p2, p3, p4, p5, p6, p7), cmd, check, retries)

    def command_int(self, cmd: int, frame: int, p1=0.0, p2=0.0, p3=0.0, p4=0.0, x=0, y=0,
                    z=0.0, check: bool = True, retries: int = 3) -> int:
        return self._cmd(lambda conf: self.conn.mav.command_int_send(
            self.sysid, 1, frame, cmd, 0, 0, p1, p2, p3, p4, x, y, z), cmd, check, retries)

    def _cmd(self, send: Callable[[int], None], cmd: int, check: bool, retries: int) -> int:
        self._acks.pop(cmd, None)
        n_texts = len(self.tel.texts)
        for attempt in range(retries + 1):
            send(min(attempt, 255))
            t0 = time.monotonic()
            while time.monotonic() - t0 < 0.5:
                self.pump(0.02)
                res = self._acks.get(cmd)
                if res:
                    if res[-1] == 5:  # IN_PROGRESS: a final ACK follows
                        continue
                    if check and res[-1] != 0:
                        raise LinkError(f"command {cmd} refused: "
                                        f"{RESULT_NAMES.get(res[-1], res[-1])}"
                                        f"{self._texts_since(n_texts)}")
                    return res[-1]
        raise LinkError(f"no COMMAND_ACK for command {cmd} after {retries + 1} tries")

    def _last_text(self) -> str:
        return f" ({self.tel.texts[-1][2]})" if self.tel.texts else ""

    def _texts_since(self, n: int, wait: float = 0.1) -> str:
        """The STATUSTEXTs that came after index ``n`` (the vehicle explains a refusal
        there, usually just after the ACK: wait ``wait`` [s wall] for it)."""
        t0 = time.monotonic()
        while len(self.tel.texts) <= n and time.monotonic() - t0 < wait:
            self.pump(0.01)
        texts = [t for _, _, t in self.tel.texts[n:]]
        return f" ({'; '.join(texts)})" if texts else ""

    def set_mode(self, name: str) -> None:
        main, sub = PX4_MODES[name]
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (
            mavlink.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        self.command(mavlink.MAV_CMD_DO_SET_MODE, base, main, sub)
        if not self.wait_until(lambda: self.mode == name, timeout_sim=5.0, timeout_real=10.0):
            raise LinkError(f"mode {name} accepted but HEARTBEAT still shows {self.mode}")

    def arm(self, force: bool = False) -> None:
        self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196 if force else 0)
        self.wait_until(lambda: self.armed, timeout_sim=5.0)

    def disarm(self, force: bool = False) -> None:
        self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196 if force else 0)

    # ---- parameters -------------------------------------------------------------------
    def get_param(self, name: str, timeout_real: float = 3.0) -> tuple[float, int]:
        """(value, MAV_PARAM_TYPE); ints decoded from PX4's bytewise encoding."""
        self._params.pop(name, None)
        for _ in range(3):
            self.conn.mav.param_request_read_send(self.sysid, 1, name.encode(), -1)
            t0 = time.monotonic()
            while time.monotonic() - t0 < timeout_real / 3:
                self.pump(0.02)
                if name in self._params:
                    return self._decode(*self._params[name])
        raise LinkError(f"no PARAM_VALUE for {name}")

    @staticmethod
    def _decode(value: float, ptype: int) -> tuple[float, int]:
        if ptype in (mavlink.MAV_PARAM_TYPE_INT32, mavlink.MAV_PARAM_TYPE_UINT32,
                     mavlink.MAV_PARAM_TYPE_INT16, mavlink.MAV_PARAM_TYPE_INT8,
                     mavlink.MAV_PARAM_TYPE_UINT8, mavlink.MAV_PARAM_TYPE_UINT16):
            return float(struct.unpack("<i", struct.pack("<f", value))[0]), ptype
        return value, ptype

    def set_param(self, name: str, value: float, ptype: int | None = None) -> float:
        """PARAM_SET and wait for the echo; returns the value the vehicle reports and raises
        LinkError if it differs (PX4 refuses silently: the echo carries the old value)."""
        if ptype is None:
            _, ptype = self.get_param(name)
        if ptype == mavlink.MAV_PARAM_TYPE_REAL32:
            wire = float(value)
        else:
            wire = struct.unpack("<f", struct.pack("<i", int(value)))[0]
        for _ in range(3):
            self._params.pop(name, None)
            self.conn.mav.param_set_send(self.sysid, 1, name.encode(), wire, ptype)
            t0 = time.monotonic()
            while time.monotonic() - t0 < 1.0:
                self.pump(0.02)
                if name in self._params:
                    got, _ = self._decode(*self._params[name])
                    if abs(got - value) > 1e-5 * max(1.0, abs(value)):
                        raise LinkError(f"parameter {name}: set {value}, vehicle kept {got}")
                    return got
        raise LinkError(f"no PARAM_VALUE echo for {name}")

    def set_params_float(self, values: dict[str, float]) -> None:
        """Several REAL32 PARAM_SETs at once (one round trip: the lambdas of a multi-motor
        fault land within the same few ms of sim time), each checked against its echo."""
        todo = dict(values)
        for _ in range(3):
            for name in todo:
                self._params.pop(name, None)
                self.conn.mav.param_set_send(self.sysid, 1, name.encode(), float(todo[name]),
                                             mavlink.MAV_PARAM_TYPE_REAL32)
            t0 = time.monotonic()
            while todo and time.monotonic() - t0 < 1.0:
                self.pump(0.02)
                for name in [n for n in todo if n in self._params]:
                    got = self._params[name][0]
                    if abs(got - todo[name]) > 1e-5 * max(1.0, abs(todo[name])):
                        raise LinkError(f"parameter {name}: set {todo[name]}, vehicle kept {got}")
                    del todo[name]
            if not todo:
                return
        raise LinkError(f"no PARAM_VALUE echo for {', '.join(todo)}")

    # ---- missions ---------------------------------------------------------------------
    def upload_mission(self, items: list[dict], timeout_real: float = 10.0) -> None:
        """Upload MISSION_ITEM_INTs (dicts with frame, command, params, x, y, z) answering the
        vehicle's MISSION_REQUEST_INT by seq until its MISSION_ACK."""
        self._mission_requests.clear()
        self._mission_ack = None
        self.conn.mav.mission_count_send(self.sysid, 1, len(items), 0)
        t0 = last = time.monotonic()
        while self._mission_ack is None:
            self.pump(0.02)
            while self._mission_requests:
                seq = self._mission_requests.pop(0)
                if 0 <= seq < len(items):
                    it = items[seq]
                    self.conn.mav.mission_item_int_send(
                        self.sysid, 1, seq, it["frame"], it["command"], 0, 1,
                        it.get("p1", 0.0), it.get("p2", 0.0), it.get("p3", 0.0),
                        it.get("p4", float("nan")), it.get("x", 0), it.get("y", 0),
                        it.get("z", 0.0), 0)
                last = time.monotonic()
            now = time.monotonic()
            if now - last > 1.0 and self._mission_ack is None:  # lost COUNT: resend it
                self.conn.mav.mission_count_send(self.sysid, 1, len(items), 0)
                last = now
            if now - t0 > timeout_real:
                raise LinkError("mission upload: no MISSION_ACK")
        if self._mission_ack != 0:
            raise LinkError(f"mission upload refused: MISSION_ACK type {self._mission_ack}"
                            f"{self._last_text()}")
        self.reached.clear()
        self.mission_state = 0
