"""A small pymavlink client for the integration tests: it keeps the newest message of each
type, tracks the vehicle's sim time (time_boot_ms of its messages) and waits on
predicates in SIM time (with a wall-clock cap so a dead emulator fails fast)."""
from __future__ import annotations

import time

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav


class SimTimeout(AssertionError):
    pass


class Client:
    def __init__(self, port: int, sysid_expected: int, source_system: int = 245):
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}",
                                               source_system=source_system,
                                               source_component=190, dialect="common")
        self.sysid = sysid_expected
        self.last: dict[str, object] = {}
        self.t_ms = 0
        self.texts: list[str] = []
        self.log: list[object] = []       # every message of the vehicle, in order
        self.keep_log = True

    @property
    def mav(self):
        return self.conn.mav

    def close(self) -> None:
        self.conn.close()

    def pump(self, timeout: float = 0.05):
        # (pymavlink returns at once without reading when timeout is 0)
        m = self.conn.recv_match(blocking=timeout > 0, timeout=timeout if timeout > 0 else None)
        while m is not None:
            if m.get_srcSystem() == self.sysid and m.get_type() != "BAD_DATA":
                t = m.get_type()
                self.last[t] = m
                tb = getattr(m, "time_boot_ms", None)
                if tb is not None and t != "SYSTEM_TIME":
                    self.t_ms = max(self.t_ms, tb)
                if t == "STATUSTEXT":
                    self.texts.append(m.text)
                if self.keep_log:
                    self.log.append(m)
            m = self.conn.recv_match(blocking=False)

    def wait(self, pred, sim_s: float, wall_s: float | None = None, what: str = ""):
        """Pump until pred() is truthy; fail after sim_s of SIM time (or wall_s wall)."""
        t_end = self.t_ms + sim_s * 1000
        wall_end = time.monotonic() + (wall_s if wall_s is not None else max(10.0, sim_s * 2))
        while True:
            r = pred()
            if r:
                return r
            if self.t_ms > t_end or time.monotonic() > wall_end:
                raise SimTimeout(f"timed out after {sim_s} s sim waiting for {what or pred}; "
                                 f"last texts: {self.texts[-5:]}")
            self.pump()

    def sleep_sim(self, sim_s: float):
        t_end = self.t_ms + sim_s * 1000
        self.wait(lambda: self.t_ms >= t_end, sim_s + 1.0, what="sim time")

    def wait_msg(self, type_: str, cond=lambda m: True, sim_s: float = 5.0):
        start = len(self.log)

        def found():
            for m in self.log[start:]:
                if m.get_type() == type_ and cond(m):
                    return m
            return None
        return self.wait(found, sim_s, what=type_)

    def heartbeat(self):
        self.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def command(self, cmd: int, *p: float, sim_s: float = 3.0) -> int:
        p = list(p) + [0.0] * (7 - len(p))
        start = len(self.log)
        self.mav.command_long_send(self.sysid, 1, cmd, 0, *p)
        ack = self.wait(lambda: next((m for m in self.log[start:]
                                      if m.get_type() == "COMMAND_ACK" and m.command == cmd),
                                     None), sim_s, what=f"ACK of {cmd}")
        return ack.result

    def command_int(self, cmd: int, frame: int, p1=0.0, p2=0.0, p3=0.0, p4=0.0, x=0, y=0,
                    z=0.0, sim_s: float = 3.0) -> int:
        start = len(self.log)
        self.mav.command_int_send(self.sysid, 1, frame, cmd, 0, 0, p1, p2, p3, p4, x, y, z)
        ack = self.wait(lambda: next((m for m in self.log[start:]
                                      if m.get_type() == "COMMAND_ACK" and m.command == cmd),
                                     None), sim_s, what=f"ACK of {cmd}")
        return ack.result

    # --- convenience reads
    def rel_alt(self) -> float:
        g = self.last.get("GLOBAL_POSITION_INT")
        return g.relative_alt / 1000.0 if g else 0.0

    def armed(self) -> bool:
        hb = self.last.get("HEARTBEAT")
        return bool(hb and hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)

    def custom_mode(self) -> int:
        hb = self.last.get("HEARTBEAT")
        return hb.custom_mode if hb else -1

    def landed_state(self) -> int:
        e = self.last.get("EXTENDED_SYS_STATE")
        return e.landed_state if e else -1
