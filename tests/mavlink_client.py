"""The integration tests' view of the shared MAVLink client (`sitl.client`): the newest
message of each type, every message in order (``log``), the vehicle's sim time in ms and
waits on predicates in SIM time (with a wall-clock cap so a dead emulator fails fast).
A thin shape over `sitl.client.VehicleClient`: no pump or mode table of its own."""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mav

from sitl.client import VehicleClient, WaitTimeout


class SimTimeout(AssertionError):
    pass


class Client:
    def __init__(self, port: int, sysid_expected: int, source_system: int = 245):
        self.link = VehicleClient(port, sysid_expected, source_system=source_system,
                                  gcs_heartbeat=False)  # the tests send their own
        self.link.keep_log = True
        self.sysid = sysid_expected
        self.conn = self.link.conn

    mav = property(lambda self: self.link.mav)
    last = property(lambda self: self.link.last)
    log = property(lambda self: self.link.log)
    t_ms = property(lambda self: self.link.t_ms)
    texts = property(lambda self: [t for _, _, t in self.link.texts])
    keep_log = property(lambda self: self.link.keep_log,
                        lambda self, v: setattr(self.link, "keep_log", v))

    def close(self) -> None:
        self.link.close()

    def pump(self, timeout: float = 0.05) -> int:
        return self.link.pump(timeout)

    def wait(self, pred, sim_s: float, wall_s: float | None = None, what: str = ""):
        """Pump until pred() is truthy; fail after sim_s of SIM time (or wall_s wall)."""
        try:
            return self.link.wait(pred, sim_s, what,
                                  wall_s=wall_s if wall_s is not None else max(10.0, sim_s * 2))
        except WaitTimeout as e:
            raise SimTimeout(str(e)) from None

    def sleep_sim(self, sim_s: float):
        self.wait(self.link.slept(sim_s), sim_s + 1.0, what="sim time")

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
        try:
            return self.link.command(cmd, *p, check=False, sim_s=sim_s)
        except WaitTimeout as e:
            raise SimTimeout(str(e)) from None

    def command_int(self, cmd: int, frame: int, p1=0.0, p2=0.0, p3=0.0, p4=0.0, x=0, y=0,
                    z=0.0, sim_s: float = 3.0) -> int:
        try:
            return self.link.command(cmd, p1, p2, p3, p4, frame=frame, x=x, y=y, z=z,
                                     check=False, sim_s=sim_s)
        except WaitTimeout as e:
            raise SimTimeout(str(e)) from None

    # --- convenience reads
    def rel_alt(self) -> float:
        g = self.last.get("GLOBAL_POSITION_INT")
        return g.relative_alt / 1000.0 if g else 0.0

    def armed(self) -> bool:
        return "HEARTBEAT" in self.last and self.link.armed

    def custom_mode(self) -> int:
        return self.link.custom_mode if "HEARTBEAT" in self.last else -1

    def landed_state(self) -> int:
        return self.link.landed_state if "EXTENDED_SYS_STATE" in self.last else -1
