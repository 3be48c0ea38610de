"""A small pymavlink client for the reliability integration tests (failsafes, signing,
persisted parameters): the API link of one instance, sim time from ``time_boot_ms``,
waits on predicates in sim time, STATUSTEXTs and PARAM_VALUEs recorded.

Frames: LOCAL_POSITION_NED (north, east, down [m] from home); ``t`` is sim time [s].
"""
from __future__ import annotations

import os
import socket
import struct
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mav  # noqa: E402

WALL_GUARD = 60.0  # [s wall] no single wait may take longer (the test fails instead)
MODES = {"TAKEOFF": (4, 2), "HOLD": (4, 3), "MISSION": (4, 4), "RTL": (4, 5), "LAND": (4, 6),
         "OFFBOARD": (6, 0), "POSCTL": (3, 0)}
BY_CUSTOM = {(m << 16) | (s << 24): n for n, (m, s) in MODES.items()}


class Client:
    def __init__(self, instance: int, gcs_heartbeat: bool = True):
        self.sysid = 1 + instance
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{14540 + instance}",
                                               source_system=245, source_component=190)
        self.conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self.gcs_heartbeat = gcs_heartbeat  # send GCS HEARTBEATs at 1 Hz of sim time
        self.t = 0.0
        self.armed = False
        self.custom_mode = 0
        self.landed = 0
        self.pos = (0.0, 0.0, 0.0)
        self.vel = (0.0, 0.0, 0.0)
        self.att = (0.0, 0.0, 0.0)
        self.texts: list[tuple[float, int, str]] = []
        self.params: dict[str, float] = {}
        self.acks: list[tuple[int, int]] = []
        self.last: dict[str, object] = {}
        self.heartbeats = 0
        self._next_hb = 0.0
        self.last_hb_sent = 0.0  # [s sim] our last GCS HEARTBEAT

    def close(self) -> None:
        self.conn.close()

    @property
    def mode(self) -> str:
        return BY_CUSTOM.get(self.custom_mode, str(self.custom_mode))

    def pump(self, max_wall_s: float | None = None) -> int:
        """Read what has arrived; with max_wall_s, return after that much wall time even if
        more keeps arriving (at --speed max a busy machine may never drain the socket)."""
        n = 0
        end = None if max_wall_s is None else time.monotonic() + max_wall_s
        while end is None or time.monotonic() < end:
            try:
                m = self.conn.recv_match(blocking=False)
            except (ConnectionError, OSError):
                m = None
            if m is None:
                break
            n += 1
            if m.get_srcSystem() != self.sysid:
                continue
            t = m.get_type()
            self.last[t] = m
            tb = getattr(m, "time_boot_ms", None)
            if tb is not None and tb / 1000.0 > self.t:
                self.t = tb / 1000.0
            if t == "HEARTBEAT":
                self.heartbeats += 1
                self.armed = bool(m.base_mode & 128)
                self.custom_mode = m.custom_mode
            elif t == "EXTENDED_SYS_STATE":
                self.landed = m.landed_state
            elif t == "LOCAL_POSITION_NED":
                self.pos, self.vel = (m.x, m.y, m.z), (m.vx, m.vy, m.vz)
            elif t == "ATTITUDE":
                self.att = (m.roll, m.pitch, m.yaw)
            elif t == "STATUSTEXT":
                self.texts.append((self.t, m.severity, m.text))
            elif t == "PARAM_VALUE":
                v = m.param_value
                if m.param_type == mav.MAV_PARAM_TYPE_INT32:  # PX4 bytewise encoding
                    v = struct.unpack("<i", struct.pack("<f", v))[0]
                self.params[m.param_id] = v
            elif t == "COMMAND_ACK":
                self.acks.append((m.command, m.result))
        if self.gcs_heartbeat and self.t >= self._next_hb:
            self._next_hb = self.t + 1.0
            self.last_hb_sent = self.t
            self.conn.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 4)
        return n

    def wait(self, pred, sim_s: float, what: str = "") -> float:
        """Pump until ``pred()``; return the sim time then. AssertionError after ``sim_s``
        of sim time (or the wall guard)."""
        end = self.t + sim_s if self.t > 0 else None  # no telemetry yet: count from the first
        w_end = time.monotonic() + WALL_GUARD
        while True:
            if self.pump() == 0:
                time.sleep(0.001)
            if pred():
                return self.t
            if end is None and self.t > 0:
                end = self.t + sim_s
            if (end is not None and self.t >= end) or time.monotonic() > w_end:
                raise AssertionError(f"timeout after {sim_s} s sim waiting for {what or pred}; "
                                     f"t={self.t:.1f} mode={self.mode} armed={self.armed} "
                                     f"pos={self.pos} texts={[x[2] for x in self.texts[-8:]]}")

    def connect(self) -> None:
        self.wait(lambda: self.heartbeats > 0 and "LOCAL_POSITION_NED" in self.last, 30.0,
                  "first heartbeat")

    def sleep(self, sim_s: float) -> None:
        end = self.t + sim_s
        self.wait(lambda: self.t >= end, sim_s + 5.0, f"{sim_s} s of sim time")

    # --- requests
    def command(self, cmd: int, *p: float, expect: int | None = mav.MAV_RESULT_ACCEPTED,
                frame_int: bool = False, x: int = 0, y: int = 0, z: float = 0.0) -> int | None:
        p = list(p) + [0.0] * (7 - len(p))
        n0 = len(self.acks)
        if frame_int:
            self.conn.mav.command_int_send(self.sysid, 1, 0, cmd, 0, 0, *p[:4], x, y, z)
        else:
            self.conn.mav.command_long_send(self.sysid, 1, cmd, 0, *p)
        if expect is None:
            return None
        self.wait(lambda: any(c == cmd for c, _ in self.acks[n0:]), 5.0, f"ACK of {cmd}")
        res = next(r for c, r in self.acks[n0:] if c == cmd)
        assert res == expect, f"command {cmd}: result {res}, wanted {expect}; {self.texts[-3:]}"
        return res

    def set_param(self, name: str, value: float, check: bool = True) -> None:
        is_int = isinstance(value, int)
        wire = struct.unpack("<f", struct.pack("<i", value))[0] if is_int else float(value)
        ptype = mav.MAV_PARAM_TYPE_INT32 if is_int else mav.MAV_PARAM_TYPE_REAL32
        self.params.pop(name, None)
        self.conn.mav.param_set_send(self.sysid, 1, name.encode(), wire, ptype)
        if check:
            self.wait(lambda: name in self.params, 5.0, f"PARAM_VALUE {name}")
            want = value if is_int else struct.unpack("<f", struct.pack("<f", value))[0]
            assert self.params[name] == want, (name, self.params[name], value)

    def get_param(self, name: str) -> float:
        self.params.pop(name, None)
        self.conn.mav.param_request_read_send(self.sysid, 1, name.encode(), -1)
        self.wait(lambda: name in self.params, 5.0, f"PARAM_VALUE {name}")
        return self.params[name]

    def set_mode(self, name: str) -> None:
        main, sub = MODES[name]
        self.command(176, 1, main, sub)

    def takeoff(self, alt: float) -> None:
        """Arm, take off to ``alt`` [m] above home and wait until there (Hold)."""
        self.set_param("MIS_TAKEOFF_ALT", float(alt))
        self.command(400, 1)
        self.command(22, float("nan"), 0, 0, float("nan"), float("nan"), float("nan"),
                     float("nan"))
        self.wait(lambda: -self.pos[2] > alt - 0.5 and self.mode == "HOLD", 60.0,
                  f"takeoff to {alt} m")

    def text_seen(self, fragment: str, since: float = 0.0) -> bool:
        return any(fragment in s and t >= since for t, _sev, s in self.texts)
