"""The receive side of the MAVLink client: one pymavlink connection to a vehicle's API
link, one pump that reads what arrived and keeps the vehicle's state as heard, and waits
on predicates in the vehicle's SIM time (time_boot_ms of its messages).

Frames: LOCAL_POSITION_NED (north, east, down [m]), angles [rad]; ``t`` [s] / ``t_ms``
[ms] is the vehicle's sim time since boot. Wall time appears only in guards (a vehicle
that stopped talking fails a wait instead of hanging it) and in where a wait's sim time
starts counting: at the first datagram that arrived after the wait began (the kernel's
arrival stamp, so a backlog read late does not count). A request's reply window also
lasts at least `REPLY_MIN_WALL_S`.
"""
from __future__ import annotations

import collections
import os
import select
import socket
import struct
import threading
import time
from typing import Callable

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from sitl.api import LandedState, Mode  # noqa: E402
from sitl.client.datagrams import recv_stamped, stamp_arrivals  # noqa: E402
from sitl.client.lockstep import MAV_CMD_SIM_GRANT, LockstepClient  # noqa: E402
from sitl.paramdefs.mavlink import PARAMS as _MAVLINK_PARAMS  # noqa: E402

mavlink = mavutil.mavlink
GCS_SYSID, GCS_COMPID = 245, 190  # who we are on the link (as QGroundControl's defaults)
STALL_S = 30.0                    # [s wall] no datagram for this long: the vehicle is gone
PUMP_SLICE_S = 0.1                # [s wall] longest read between two checks of a wait
#: [s wall] a request's reply window lasts at least this long, whatever its sim-time
#: length: the round trip costs wall time, which at --speed x is x times as much sim time
#: (a loaded machine's 0.1 s is 1 s of sim at 10x); PX4's own retries count wall time too
REPLY_MIN_WALL_S = 0.5
_INT_TYPES = frozenset((mavlink.MAV_PARAM_TYPE_INT32, mavlink.MAV_PARAM_TYPE_UINT32,
                        mavlink.MAV_PARAM_TYPE_INT16, mavlink.MAV_PARAM_TYPE_UINT16,
                        mavlink.MAV_PARAM_TYPE_INT8, mavlink.MAV_PARAM_TYPE_UINT8))


# The default port plan, from its declaration (mavlink.api_remote_base etc.).
_PORT = {p.name: p.default for p in _MAVLINK_PARAMS if p.name.endswith(("_base", "_port"))}


def api_port(instance: int) -> int:
    """UDP port on 127.0.0.1 the vehicle of ``instance`` sends its API link to (a ground
    station, MAVSDK or this client listens there)."""
    return _PORT["api_remote_base"] + instance


def vehicle_ports(instance: int) -> tuple[int, int]:
    """The vehicle's own local UDP ports (API link, GCS link) for ``instance``."""
    return _PORT["api_local_base"] + instance, _PORT["gcs_local_base"] + instance



# [bytes] receive buffer asked for: the default (~200 KB) holds ~0.3 s of telemetry at
# --speed 10, so a client starved that long by a busy machine lost one-shot messages
# (MISSION_ITEM_REACHED); 4 MB holds several seconds.
RCVBUF = 4 << 20


def _always_alive() -> bool:
    return True


def _no_abort() -> str | None:
    return None

class LinkError(Exception):
    """The vehicle did not answer (no telemetry, no ACK), or refused a request."""


class WaitTimeout(LinkError):
    """A wait's sim-time (or wall-time) budget ran out before its predicate held."""


def mode_name(custom_mode: int) -> str:
    """PX4 custom_mode -> mode name (`sitl.api.Mode`), or UNKNOWN(<value>)."""
    m = Mode.from_custom_mode(custom_mode)
    return m.name if m is not None else f"UNKNOWN({custom_mode})"


def decode_param(value: float, ptype: int) -> float | int:
    """PARAM_VALUE's float -> the value: integers travel bytewise in the float (PX4)."""
    if ptype in _INT_TYPES:
        return struct.unpack("<i", struct.pack("<f", value))[0]
    return value


def encode_param(value: float, ptype: int) -> float:
    return float(value) if ptype not in _INT_TYPES else \
        struct.unpack("<f", struct.pack("<i", int(value)))[0]


class Link(LockstepClient):
    """The vehicle ``sysid`` as heard on 127.0.0.1:``port`` (udpin; instance i sends to
    14540+i). ``gcs_heartbeat``: send our GCS HEARTBEAT once per second of sim time, as a
    ground station running at the vehicle's pace would. ``reader_thread``: a thread takes
    datagrams off the socket at once (parsed in `pump`), so a stalled client does not
    make the kernel drop telemetry (soak runs)."""

    link_error = LinkError

    def __init__(self, port: int, sysid: int, source_system: int = GCS_SYSID,
                 source_component: int = GCS_COMPID, gcs_heartbeat: bool = True,
                 reader_thread: bool = False, rcvbuf: int = RCVBUF, conn=None):
        # ``conn``: a pymavlink connection the caller already has (port is then unused)
        self.conn = conn or mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{port}", dialect="common", source_system=source_system,
            source_component=source_component)
        self.sock = self.conn.port
        if rcvbuf:   # the kernel caps it at net.core.rmem_max
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        self._stamped = stamp_arrivals(self.sock)   # else: a datagram's arrival is its read
        self._rx_wall = 0.0           # [s, time.time()] arrival of the datagram being read
        self._since: float | None = None    # when the current wait began [s, time.time()] ...
        self.window_t: float | None = None   # ... and the vehicle's sim time [s] then
        self.sysid, self.source_system = sysid, source_system
        self.gcs_heartbeat = gcs_heartbeat
        self.t_ms = 0                 # [ms sim] newest time_boot_ms heard
        self.t_real_last_rx = time.monotonic()
        self.received = 0             # datagrams' messages parsed, from anyone
        self.last: dict[str, object] = {}   # newest message of each type
        self.log: list[object] = []         # every message of the vehicle (keep_log)
        self.keep_log = False
        self.heartbeats = 0
        self.hb_t_ms: list[int] = []        # [ms sim] when each HEARTBEAT came
        self.armed = False
        self.custom_mode = 0
        self.landed_state = int(LandedState.UNDEFINED)
        self.pos = (0.0, 0.0, 0.0)    # [m] NED
        self.vel = (0.0, 0.0, 0.0)    # [m/s] NED
        self.att = (0.0, 0.0, 0.0)    # roll, pitch, yaw [rad]
        self.lat = self.lon = None    # [deg]
        self.home: tuple[float, float, float] | None = None  # lat, lon [deg], alt AMSL [m]
        # Home in the local frame [m]: the local frame's origin stays at the spawn point,
        # home moves to wherever the vehicle is armed (as PX4).
        self.home_ned = (0.0, 0.0, 0.0)
        self.mission_seq, self.mission_state, self.mission_total = -1, 0, 0
        self.reached: dict[int, float] = {}  # seq -> t [s sim]
        self.texts: list[tuple[float, int, str]] = []  # (t, severity, text) STATUSTEXT
        self.acks: list[tuple[int, int]] = []          # (command, result) COMMAND_ACK
        self.params: dict[str, float | int] = {}       # decoded PARAM_VALUEs
        self.param_types: dict[str, int] = {}
        self.mission_requests: list[int] = []          # seqs the vehicle asked us for
        self.mission_acks: list[int] = []              # MISSION_ACK types sent to us
        self.last_hb_sent = 0.0       # [s sim] our last GCS HEARTBEAT
        self._next_hb_ms = 0
        # Hooks for a caller (set with `watch`): a process check, a reason to stop
        # waiting, work per wait step.
        self.alive: Callable[[], bool] = _always_alive
        self.abort: Callable[[], str | None] = _no_abort
        self.on_pump: Callable[[], None] | None = None
        self._queue: collections.deque | None = None
        # lockstep (`enable_lockstep`): grant step [ms] (None: off), the sim time the
        # vehicle was last paused at [ms], a grant not yet answered, anything sent since
        # the last barrier, and a hook giving the next sim time [s] to stop at exactly
        self.lockstep_ms: int | None = None
        self.horizon_ms = 0
        self._pending_ms: int | None = None
        self._dirty = True
        self.lockstep_stop: Callable[[], float | None] | None = None
        if reader_thread:
            self._queue = collections.deque()
            self.max_backlog = 0
            self._arrived = threading.Event()
            threading.Thread(target=self._read, daemon=True).start()

    @property
    def t(self) -> float:
        """The vehicle's sim time [s] since boot, as last heard."""
        return self.t_ms / 1000.0

    @property
    def mode(self) -> str:
        return mode_name(self.custom_mode)

    @property
    def mav(self):
        return self.conn.mav

    def close(self) -> None:
        try:
            self.conn.close()
        except OSError:
            pass

    def send_heartbeat(self) -> None:
        self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                     0, 0, mavlink.MAV_STATE_ACTIVE)

    # ---- receive ----------------------------------------------------------------------
    def _recv(self) -> tuple[bytes, float]:
        return recv_stamped(self.sock, self.conn, self._stamped)

    def _read(self) -> None:
        q = self._queue
        self.sock.setblocking(True)
        while True:
            try:
                q.append(self._recv())
            except OSError:
                return
            self._arrived.set()

    def _messages(self, wait: float, max_wall_s: float | None):
        end = None if max_wall_s is None else time.monotonic() + max_wall_s
        if self._queue is not None:
            q = self._queue
            if not q and wait > 0:
                self._arrived.wait(wait)
            self._arrived.clear()
            self.max_backlog = max(self.max_backlog, len(q))
            while q and (end is None or time.monotonic() < end):
                data, self._rx_wall = q.popleft()
                yield from self.conn.mav.parse_buffer(data) or ()
            return
        if wait > 0 and not select.select([self.sock], [], [], wait)[0]:
            return
        conn = self.conn
        while end is None or time.monotonic() < end:
            try:
                data, self._rx_wall = self._recv()
            except OSError:               # nothing left (non-blocking), or closed
                return
            if conn.first_byte:           # as pymavlink's recv_msg: MAVLink 1 or 2
                conn.auto_mavlink_version(data)
            mav = conn.mav
            try:    # parse_char, not parse_buffer: no second call for the usual one message
                m = mav.parse_char(data)
                while m is not None:
                    conn.post_message(m)  # its flightmode, target_system, messages
                    yield m
                    m = mav.parse_char(b"") if mav.buf_len() else None
            except Exception:             # pymavlink raises on some garbage: skip the rest
                continue

    def watch(self, alive: Callable[[], bool] | None = None,
              abort: Callable[[], str | None] | None = None,
              on_pump: Callable[[], None] | None = None) -> None:
        """Hooks every wait calls: ``alive()`` False once the vehicle's process exited,
        ``abort()`` a reason to stop waiting (else None), ``on_pump()`` work per wait step.
        None leaves a hook as it is."""
        if alive is not None:
            self.alive = alive
        if abort is not None:
            self.abort = abort
        if on_pump is not None:
            self.on_pump = on_pump

    def pump(self, wait: float = 0.0, max_wall_s: float | None = None) -> int:
        """Handle every message waiting (at most ``max_wall_s`` [s wall] of them: at
        --speed max a busy machine may never drain the socket); block up to ``wait``
        [s wall] for the first. Then our GCS HEARTBEAT, if one is due (once the vehicle
        was heard: before, there is no one to send to). Returns how many messages were read."""
        n = 0
        for m in self._messages(wait, max_wall_s):
            n += 1
            if m.get_srcSystem() == self.sysid and m.get_type() != "BAD_DATA":
                self._handle(m)
                if self._since is not None and self._rx_wall >= self._since \
                        and self.t_ms > 0:
                    self._since, self.window_t = None, self.t   # the window begins
        self.received += n
        if self.gcs_heartbeat and self.heartbeats and self.t_ms >= self._next_hb_ms \
                and self._pending_ms is None:   # lockstep: only sent while paused
            self._next_hb_ms = self.t_ms + 1000
            self.last_hb_sent = self.t
            self.send_heartbeat()
        return n

    def _handle(self, m) -> None:
        self.t_real_last_rx = time.monotonic()
        tp = m.get_type()
        tb = getattr(m, "time_boot_ms", None)
        if tb is not None and tb > self.t_ms:
            self.t_ms = tb
        if tp != "HEARTBEAT" or m.get_srcComponent() == 1:   # the camera (100) has its own
            self.last[tp] = m
        if self.keep_log:
            self.log.append(m)
        self.on_message(tp, m)
        if tp == "HEARTBEAT":
            if m.get_srcComponent() != 1:
                return
            self.heartbeats += 1
            self.hb_t_ms.append(self.t_ms)
            self.armed = bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
            self.custom_mode = m.custom_mode
        elif tp == "LOCAL_POSITION_NED":
            self.pos, self.vel = (m.x, m.y, m.z), (m.vx, m.vy, m.vz)
        elif tp == "ATTITUDE":
            self.att = (m.roll, m.pitch, m.yaw)
        elif tp == "GLOBAL_POSITION_INT":
            self.lat, self.lon = m.lat / 1e7, m.lon / 1e7
        elif tp == "EXTENDED_SYS_STATE":
            self.landed_state = m.landed_state
        elif tp == "HOME_POSITION":
            self.home = (m.latitude / 1e7, m.longitude / 1e7, m.altitude / 1000.0)
            self.home_ned = (m.x, m.y, m.z)
        elif tp == "MISSION_CURRENT":
            self.mission_seq = m.seq
            self.mission_state = getattr(m, "mission_state", 0) or 0
            self.mission_total = getattr(m, "total", 0) or 0
        elif tp == "MISSION_ITEM_REACHED":
            self.reached.setdefault(m.seq, self.t)
        elif tp == "COMMAND_ACK":
            if m.command == MAV_CMD_SIM_GRANT:
                self._grant_ack(m)
                return
            self.acks.append((m.command, m.result))
        elif tp == "PARAM_VALUE":
            self.params[m.param_id] = decode_param(m.param_value, m.param_type)
            self.param_types[m.param_id] = m.param_type
        elif tp in ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"):
            # any mission type: a client uploads one list (mission, fence, rally) at a time
            if m.target_system == self.source_system:
                if tp == "MISSION_ACK":
                    self.mission_acks.append(m.type)
                else:
                    self.mission_requests.append(m.seq)
        elif tp == "STATUSTEXT":
            text = m.text if isinstance(m.text, str) else m.text.decode(errors="replace")
            self.texts.append((self.t, m.severity, text.rstrip("\x00")))

    def on_message(self, tp: str, m) -> None:
        """Called with each message of the vehicle (``t`` already advanced) before the
        state above is updated from it, so a subclass can record what changed."""

    # ---- waiting ----------------------------------------------------------------------
    def wait(self, pred: Callable[[], object], sim_s: float | None, what: str = "",
             wall_s: float | None = None, stall_s: float = STALL_S, min_wall_s: float = 0.0):
        """Pump until ``pred()`` is truthy and return its value. `WaitTimeout` once
        ``sim_s`` [s sim] pass first (None: no sim limit), but not before ``min_wall_s``
        [s wall], or once ``wall_s`` [s wall] pass; `LinkError` when the vehicle sends
        nothing for ``stall_s`` [s wall], its process exited or ``abort()`` gives a reason.
        The ``sim_s`` count starts at the vehicle's present when the wait begins (a request
        sent just before: when it went out): at the first message of the vehicle that
        arrived after that, so a backlog this client reads late is not counted (nor the
        time before the first telemetry); `window_t` holds that sim time [s]."""
        self._since, self.window_t = time.time(), None
        end = None
        w_min = time.monotonic() + min_wall_s
        w_end = None if wall_s is None else time.monotonic() + max(wall_s, min_wall_s)
        while True:
            if self.on_pump is not None:
                self.on_pump()
            r = pred()
            if r:
                return r
            if end is None and sim_s is not None and self.window_t is not None:
                end = self.window_t + sim_s
            if (end is not None and self.t >= end and time.monotonic() >= w_min) or \
                    (w_end is not None and time.monotonic() > w_end):
                raise WaitTimeout(f"timed out after {sim_s} s sim waiting for {what or pred}; "
                                  f"t={self.t:.1f} mode={self.mode} armed={self.armed} "
                                  f"pos={self.pos} texts={[x[2] for x in self.texts[-8:]]}")
            if self.lockstep_ms and (self.heartbeats or getattr(self.conn, "clients", None)):
                self._lockstep_advance(end)   # the vehicle was heard: grants reach it
            else:   # bounded: a flood it cannot keep up with must not hide the deadline
                self.pump(0.02, max_wall_s=PUMP_SLICE_S)
            why = self.abort()
            if why:
                raise LinkError(why)
            quiet = time.monotonic() - self.t_real_last_rx
            if quiet > 0.5 and not self.alive():
                raise LinkError("the emulator process exited")
            if quiet > stall_s:
                raise LinkError(f"no telemetry for {stall_s:.0f} s (wall time)")

    def sleep(self, sim_s: float) -> None:
        """Let ``sim_s`` [s] of the vehicle's sim time pass from its present (pumping)."""
        self.wait(self.slept(sim_s), sim_s + 5.0, f"{sim_s} s of sim time")

    def slept(self, sim_s: float) -> Callable[[], bool]:
        """The predicate of `sleep`, for a `wait` of one's own: true once ``sim_s`` [s]
        passed since that wait's window began (`window_t`)."""
        return lambda: self.window_t is not None and self.t >= self.window_t + sim_s
