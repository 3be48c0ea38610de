"""Telemetry: a table message -> (builder, default rate), and a per-link scheduler gated
on SIM time (next_due += period), so rates hold at any speed factor. Each due message is
built and encoded once per poll and the same bytes go to every link that wants it.

Builders read the vehicle through `sitl.api.VehicleView`: ground truth (`VehicleState`,
NED/FRD), and for the sensor messages (HIGHRES_IMU, GPS_RAW_INT, SCALED_PRESSURE) a sample
of the vehicle's sensors, taken when the message is due; the state messages carry the
vehicle's estimates (noisy only when ``sensors.noise_on_state`` is set).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from pymavlink.dialects.v20 import common as mav

from sitl.mavlink import camera, diagnosis as diag_tm, geo, telemetry as tm
from sitl.mavlink import world


@dataclass(frozen=True)
class StreamDef:
    name: str
    msg_id: int
    hz: float                    # default rate; 0 = only on request
    build: Callable[[object], object]
    cls: type | None = None      # with args: the message class ...
    args: Callable[[object], tuple] | None = None  # ... and its constructor arguments
    when: Callable[[object], bool] | None = None   # streamed only while this holds
    many: Callable[[object], list] | None = None   # or: arguments of several messages


def _def(name: str, hz: float, build, when=None) -> StreamDef:
    return StreamDef(name, getattr(mav, f"MAVLINK_MSG_ID_{name}"), hz, build, when=when)


def _fast(name: str, hz: float, args) -> StreamDef:
    """A stream whose builder gives constructor arguments: framed without a message
    object when sent (`Encoder.encode_args`), built as one on request."""
    cls = getattr(mav, f"MAVLink_{name.lower()}_message")
    return StreamDef(name, cls.id, hz, lambda n: cls(*args(n)), cls, args)


def _many(name: str, hz: float, many, build) -> StreamDef:
    """A stream that sends several messages at each instant (NAMED_VALUE_FLOAT's eight
    names): ``many(node)`` gives their constructor arguments; ``build`` one message."""
    cls = getattr(mav, f"MAVLink_{name.lower()}_message")
    return StreamDef(name, cls.id, hz, build, cls, many=many)


# Order matters at start-up: SYS_STATUS before the first HEARTBEAT (MAVSDK health).
TABLE: tuple[StreamDef, ...] = (
    _def("SYS_STATUS", 2.0, tm.sys_status),
    _def("HEARTBEAT", 1.0, tm.heartbeat),
    _def("EXTENDED_SYS_STATE", 5.0, tm.extended_sys_state),
    _fast("ATTITUDE", 50.0, tm.attitude_args),
    _fast("ATTITUDE_QUATERNION", 50.0, tm.attitude_quaternion_args),
    _fast("GLOBAL_POSITION_INT", 50.0, tm.global_position_int_args),
    _fast("LOCAL_POSITION_NED", 50.0, tm.local_position_ned_args),
    _def("GPS_RAW_INT", 5.0, tm.gps_raw_int),
    _def("HOME_POSITION", 0.5, tm.home_position),
    _def("BATTERY_STATUS", 1.0, tm.battery_status),
    _fast("VFR_HUD", 10.0, tm.vfr_hud_args),
    _fast("SERVO_OUTPUT_RAW", 50.0, tm.servo_output_raw_args),
    _fast("ACTUATOR_OUTPUT_STATUS", 50.0, tm.actuator_output_status_args),
    _fast("HIGHRES_IMU", 50.0, tm.highres_imu_args),
    _def("SCALED_PRESSURE", 5.0, tm.scaled_pressure),
    _def("MISSION_CURRENT", 1.0, tm.mission_current),
    _def("SYSTEM_TIME", 1.0, tm.system_time),
    _def("AUTOPILOT_VERSION", 0.0, tm.autopilot_version),
    _def("ALTITUDE", 0.0, tm.altitude),
    _def("ODOMETRY", 0.0, tm.odometry),
    # issue 11: PX4's gimbal manager (autopilot) and its gimbal device's attitude
    _def("GIMBAL_DEVICE_ATTITUDE_STATUS", 10.0, camera.gimbal_device_attitude_status),
    _def("GIMBAL_MANAGER_STATUS", 1.0, camera.gimbal_manager_status),
    _def("GIMBAL_MANAGER_INFORMATION", 0.0, camera.gimbal_manager_information),
    _many("NAMED_VALUE_FLOAT", diag_tm.RATE_HZ, diag_tm.named_value_float_args,  # issue 14
          diag_tm.named_value_float),
    _def("WIND_COV", 1.0, world.wind_cov),      # issue 13: the vehicle's wind estimate
    _def("FENCE_STATUS", 1.0, geo.fence_status),
    _def("ORBIT_EXECUTION_STATUS", 5.0, geo.orbit_execution_status, when=geo.orbiting),
    _def("ESTIMATOR_STATUS", 1.0, world.estimator_status),   # issue 13: solution flags
)
BY_NAME = {d.name: d for d in TABLE}
BY_ID = {d.msg_id: d for d in TABLE}
UNSCALED = ("HEARTBEAT",)   # rate_scale never slows the heartbeat (clients drop the link)
# What a new listener gets at once (start-up, first contact, a fixed remote that began to
# listen): SYS_STATUS first (MAVSDK's health reads it), then the autopilot's HEARTBEAT, not
# the camera's: pymavlink's wait_heartbeat() takes the first HEARTBEAT it reads as the
# vehicle's.
GREETING = ("SYS_STATUS", "HEARTBEAT")


class Streams:
    """Per-link schedules: ``_sched[link][name] = [period_us (0 off), next_due_us]``."""

    def __init__(self, node, rate_scale: float = 1.0):
        self.node = node
        self.rate_scale = rate_scale
        self._sched: dict[object, dict[str, list[int]]] = {}
        # the same schedule lists by stream: [(StreamDef, [(link, [period, next]), ...])]
        self._rows: list[tuple[StreamDef, list[tuple[object, list[int]]]]] = []
        self._next_due = 0      # [us] nothing is due before this (0: look)
        # called after a stream period changed (a new link, SET_MESSAGE_INTERVAL): the app
        # caps its chunks at `fastest_us` (`sitl.clock.Clock.fit`)
        self.on_rates: Callable[[], None] | None = None
        self.errors = 0
        # called with the links about to get the autopilot's HEARTBEAT: a component's own
        # HEARTBEAT sent just before it, so pymavlink's "last HEARTBEAT" stays the vehicle's
        self.before_heartbeat: Callable[[], bytes] | None = None

    def _default_period(self, d: StreamDef, link) -> int:
        hz = link.spec.rates.get(d.name, None)
        if hz is None:
            hz = d.hz * (1.0 if d.name in UNSCALED else self.rate_scale)
        return int(round(1e6 / hz)) if hz and hz > 0 else 0

    def add_link(self, link, t_us: int) -> None:
        self._sched[link] = {d.name: [self._default_period(d, link), t_us] for d in TABLE}
        self._rows = [(d, [(lk, s[d.name]) for lk, s in self._sched.items()]) for d in TABLE]
        self._next_due = 0
        self._rates_changed()

    # --- lookup / control
    def name_of(self, msg_id: int) -> str | None:
        d = BY_ID.get(msg_id)
        return d.name if d else None

    def build(self, name: str):
        return BY_NAME[name].build(self.node)

    def build_by_id(self, msg_id: int):
        d = BY_ID.get(msg_id)
        return None if d is None else d.build(self.node)

    def set_interval(self, link, name: str, interval_us: float) -> None:
        """SET_MESSAGE_INTERVAL semantics: -1 stop, 0 default, > 0 interval [us]."""
        s = self._sched[link][name]
        if interval_us < 0:
            s[0] = 0
        elif interval_us == 0:
            s[0] = self._default_period(BY_NAME[name], link)
        else:
            s[0] = max(1, int(interval_us))
        s[1] = self.node.vehicle.t_us  # take effect now
        self._next_due = 0
        self._rates_changed()

    @property
    def next_due(self) -> int:
        """[us] the earliest sim time a message is due (0: not known until the next poll)."""
        return self._next_due

    def _rates_changed(self) -> None:
        if self.on_rates is not None:
            self.on_rates()

    def fastest_us(self) -> int:
        """The shortest period [us] any link streams a message at (1 << 62: none)."""
        return min((sl[0] for sched in self._sched.values() for sl in sched.values()
                    if sl[0] > 0), default=1 << 62)

    def interval_us(self, link, name: str) -> int:
        p = self._sched[link][name][0]
        return p if p > 0 else -1

    def rate_hz(self, link, name: str) -> float:
        p = self._sched[link][name][0]
        return 1e6 / p if p > 0 else 0.0

    # --- the per-poll work
    def poll(self, t_us: int, send: Callable[[list, list], None],
             only: frozenset | None = None) -> None:
        """Send every message due at sim time ``t_us`` (once per link, even if a chunk
        spans several periods: a late stream resyncs instead of bursting); with ``only``,
        only those of the streams named there.

        Each due message is built and encoded once; the frames go out in one
        ``send(frames, links)`` call per group of links that want the same frames (with
        default rates: one call for all links), in table order, so the transport loops
        over addresses and frames without a call per frame (any new TABLE row too)."""
        if t_us < self._next_due:
            return  # most polls at high speed: nothing due yet
        nxt = 1 << 62
        # frames and the links that want them; ``key`` the tuple of links, in link order
        groups: dict[tuple, list] = {}
        node = self.node
        for d, entries in self._rows:
            if only is not None and d.name not in only:
                continue
            due = None
            for link, sl in entries:
                p = sl[0]
                if p <= 0:
                    continue
                if t_us >= sl[1]:
                    sl[1] += p
                    if sl[1] <= t_us:
                        sl[1] = t_us + p
                    if due is None:
                        due = (link,)
                    else:
                        due += (link,)
                if sl[1] < nxt:
                    nxt = sl[1]
            if due is None or (d.when is not None and not d.when(node)):
                continue
            try:
                if d.args is not None:
                    data = (node.encode_args(d.cls, d.args(node)),)
                elif d.many is not None:
                    data = [node.encode_args(d.cls, a) for a in d.many(node)]
                else:
                    data = (node.encode(d.build(node)),)
            except Exception as e:  # a builder bug must not stop the heartbeat
                self.errors += 1
                node.log_error(f"stream {d.name}", e)
                continue
            frames = groups.get(due)
            if frames is None:
                frames = groups[due] = []
            if d.name == "HEARTBEAT" and self.before_heartbeat is not None and only is None:
                # the camera's goes just before ours; not in a GREETING (`only`)
                frames.append(self.before_heartbeat())
            frames.extend(data)
        self._next_due = nxt if only is None else 0   # the others are still due
        for links, frames in groups.items():
            send(frames, links)

    def due_now(self, link, names: tuple[str, ...]) -> None:
        """Make the named streams due at once on ``link`` (first contact, start-up)."""
        t = self.node.vehicle.t_us
        for n in names:
            self._sched[link][n][1] = t
        self._next_due = 0
