"""The scenario's view of the vehicle: the shared MAVLink client (`sitl.client`) plus a
telemetry recorder (time series and events for the report and the expectations) and the
few facts the expectations ask about (landed after flying, a crash reported).

Frames: LOCAL_POSITION_NED (north, east, down [m] from home), angles [rad] inside, sim
time ``t`` [s] since vehicle boot.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from sitl.api import LandedState
from sitl.client import LinkError, VehicleClient as _Client, WaitTimeout, mavlink  # noqa: F401
from sitl.client import mode_name

_IN_AIR = (LandedState.IN_AIR, LandedState.TAKEOFF, LandedState.LANDING)


@dataclass
class Telemetry:
    """What the client has heard, as time series in sim time [s]."""

    pos: list = field(default_factory=list)     # (t, n, e, d, vn, ve, vd)  LOCAL_POSITION_NED
    att: list = field(default_factory=list)     # (t, roll, pitch, yaw) [rad]  ATTITUDE
    events: list = field(default_factory=list)  # (t, kind, text)
    texts: list = field(default_factory=list)   # (t, severity, text)  STATUSTEXT


class VehicleClient(_Client):
    """The API link of one vehicle (instance i: we listen on 127.0.0.1:14540+i), recording
    telemetry as it pumps. Commands are resent up to 3 times without an ACK."""

    STATE_MSGS = ("LOCAL_POSITION_NED", "ATTITUDE", "GLOBAL_POSITION_INT")
    # Streams this client never reads: stopped so neither side spends time on them.
    UNUSED_MSGS = ("ATTITUDE_QUATERNION", "SERVO_OUTPUT_RAW", "ACTUATOR_OUTPUT_STATUS",
                   "HIGHRES_IMU", "VFR_HUD", "GPS_RAW_INT", "SCALED_PRESSURE",
                   "BATTERY_STATUS", "SYS_STATUS", "SYSTEM_TIME",
                   # issues 11-14: 80 Hz of NAMED_VALUE_FLOAT alone was half of what a
                   # campaign run's client parsed (the diagnosis is judged from the logs)
                   "NAMED_VALUE_FLOAT", "GIMBAL_DEVICE_ATTITUDE_STATUS",
                   "GIMBAL_MANAGER_STATUS", "WIND_COV", "FENCE_STATUS", "ESTIMATOR_STATUS")

    def __init__(self, port: int, sysid: int, **kw):
        super().__init__(port, sysid, **kw)
        self.tel = Telemetry(texts=self.texts)
        self.was_in_air = False
        self.landed_after_air = False
        self.crashed_t: float | None = None
        self._mode_seen = "UNKNOWN"
        self.photos: list = []     # (t, n, e, alt above home, image index) of each photo

    @property
    def n(self) -> float:
        return self.pos[0]

    @property
    def e(self) -> float:
        return self.pos[1]

    @property
    def d(self) -> float:
        return self.pos[2]

    def on_message(self, tp: str, m) -> None:
        t, ev = self.t, self.tel.events
        if tp == "HEARTBEAT" and m.get_srcComponent() == 1:
            armed = bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
            if armed != self.armed:
                ev.append((t, "armed" if armed else "disarmed", ""))
                if not armed and self.was_in_air and -self.d < 0.5:
                    self.landed_after_air = True  # disarmed on the ground (not a kill aloft)
            mode = mode_name(m.custom_mode)
            if mode != self._mode_seen:
                ev.append((t, "mode", mode))
            self._mode_seen = mode
        elif tp == "LOCAL_POSITION_NED":
            self.tel.pos.append((t, m.x, m.y, m.z, m.vx, m.vy, m.vz))
        elif tp == "ATTITUDE":
            self.tel.att.append((t, m.roll, m.pitch, m.yaw))
        elif tp == "EXTENDED_SYS_STATE":
            ls = m.landed_state
            if ls != self.landed_state:
                ev.append((t, "landed_state", str(ls)))
            if ls in _IN_AIR:
                self.was_in_air = True
            elif ls == LandedState.ON_GROUND and self.was_in_air:
                self.landed_after_air = True
        elif tp == "MISSION_CURRENT":
            st = getattr(m, "mission_state", 0) or 0
            if st != self.mission_state and st:
                ev.append((t, "mission_state", str(st)))
        elif tp == "MISSION_ITEM_REACHED":
            if m.seq not in self.reached:
                ev.append((t, "mission_item_reached", str(m.seq)))
        elif tp == "CAMERA_IMAGE_CAPTURED" and self.home is not None:
            n, e = self.local_of(m.lat / 1e7, m.lon / 1e7)
            self.photos.append((t, n, e, m.relative_alt / 1000.0, m.image_index))
        elif tp == "STATUSTEXT":
            text = m.text if isinstance(m.text, str) else m.text.decode(errors="replace")
            text = text.rstrip("\x00")
            ev.append((t, "statustext", text))
            if "crash" in text.lower() and self.crashed_t is None:
                self.crashed_t = t

    def wait_until(self, pred: Callable[[], bool], timeout_sim: float | None = None,
                   timeout_real: float = 30.0, on_pump: Callable[[], None] | None = None) -> bool:
        """Pump until ``pred()``; False when ``timeout_sim`` [s sim] passes first. Raises
        LinkError when no message arrives for ``timeout_real`` [s wall time]."""
        self.on_pump = on_pump
        try:
            self.wait(pred, timeout_sim, stall_s=timeout_real)
            return True
        except WaitTimeout:
            return False
        finally:
            self.on_pump = None

    def set_rates(self, hz: float) -> None:
        """The state messages at ``hz``, the unused ones stopped."""
        super().set_rates(hz, self.STATE_MSGS, self.UNUSED_MSGS)

    def command(self, cmd: int, *p: float, retries: int = 3, sim_s: float = 1.0, **kw) -> int:
        return super().command(cmd, *p, retries=retries, sim_s=sim_s, **kw)

    def command_int(self, cmd: int, frame: int, p1=0.0, p2=0.0, p3=0.0, p4=0.0, x=0, y=0,
                    z=0.0, **kw) -> int:
        return self.command(cmd, p1, p2, p3, p4, frame=frame, x=x, y=y, z=z, **kw)

    def set_params_float(self, values: dict[str, float]) -> None:
        self.set_params(values, mavlink.MAV_PARAM_TYPE_REAL32)
