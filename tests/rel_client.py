"""The reliability integration tests' view of the shared MAVLink client (`sitl.client`):
failsafes, signing, persisted parameters. The API link of one instance, sim time from
``time_boot_ms``, waits on predicates in sim time that fail as assertions, STATUSTEXTs
and PARAM_VALUEs recorded. A thin shape over `sitl.client.VehicleClient`.

Frames: LOCAL_POSITION_NED (north, east, down [m] from home); ``t`` is sim time [s].
"""
from __future__ import annotations

import struct

from pymavlink.dialects.v20 import common as mav

from sitl.api import Mode
from sitl.client import LinkError, VehicleClient, api_port

WALL_GUARD = 60.0  # [s wall] no single wait may take longer (the test fails instead)
_STATE = ("t", "armed", "custom_mode", "pos", "vel", "att", "texts", "params", "acks",
          "last", "heartbeats", "last_hb_sent", "mode", "conn", "sysid")


class Client:
    def __init__(self, instance: int, gcs_heartbeat: bool = True):
        self.link = VehicleClient(api_port(instance), 1 + instance,
                                  gcs_heartbeat=gcs_heartbeat, rcvbuf=4 << 20)

    def __getattr__(self, name):  # the received state, read-only, as the link holds it
        if name in _STATE:
            return getattr(self.link, name)
        raise AttributeError(name)

    landed = property(lambda self: self.link.landed_state)
    gcs_heartbeat = property(lambda self: self.link.gcs_heartbeat,
                             lambda self, v: setattr(self.link, "gcs_heartbeat", v))

    def close(self) -> None:
        self.link.close()

    def pump(self, max_wall_s: float | None = None) -> int:
        return self.link.pump(0.0, max_wall_s)

    def wait(self, pred, sim_s: float, what: str = "") -> float:
        """Pump until ``pred()``; return the sim time then. AssertionError after ``sim_s``
        of sim time (or the wall guard). Reads what arrived before the first check."""
        self.link.pump()
        try:
            self.link.wait(pred, sim_s, what, wall_s=WALL_GUARD, stall_s=WALL_GUARD)
        except LinkError as e:
            raise AssertionError(str(e)) from None
        return self.t

    def connect(self) -> None:
        self.wait(lambda: self.heartbeats > 0 and "LOCAL_POSITION_NED" in self.last, 30.0,
                  "first heartbeat")

    def sleep(self, sim_s: float) -> None:
        self.wait(self.link.slept(sim_s), sim_s + 5.0, f"{sim_s} s of sim time")

    # --- requests
    def command(self, cmd: int, *p: float, expect: int | None = mav.MAV_RESULT_ACCEPTED,
                frame_int: bool = False, x: int = 0, y: int = 0, z: float = 0.0) -> int | None:
        frame = 0 if frame_int else None
        if expect is None:
            self.link.send_command(cmd, *p, frame=frame, x=x, y=y, z=z)
            return None
        try:
            res = self.link.command(cmd, *p, frame=frame, x=x, y=y, z=z, check=False,
                                    sim_s=5.0)
        except LinkError as e:
            raise AssertionError(str(e)) from None
        assert res == expect, f"command {cmd}: result {res}, wanted {expect}; {self.texts[-3:]}"
        return res

    def set_param(self, name: str, value: float, check: bool = True) -> None:
        is_int = isinstance(value, int)
        ptype = mav.MAV_PARAM_TYPE_INT32 if is_int else mav.MAV_PARAM_TYPE_REAL32
        try:
            self.link.set_param(name, value, ptype, wait=check, retries=0)
        except LinkError as e:
            if check:
                raise AssertionError(str(e)) from None
        if check:
            want = value if is_int else struct.unpack("<f", struct.pack("<f", value))[0]
            assert self.params[name] == want, (name, self.params[name], value)

    def get_param(self, name: str) -> float:
        try:
            return self.link.get_param(name, retries=0)
        except LinkError as e:
            raise AssertionError(str(e)) from None

    def set_mode(self, name: str) -> None:
        m = Mode[name]
        self.command(176, 1, m.main, m.sub)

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
