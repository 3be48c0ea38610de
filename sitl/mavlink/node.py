"""MavlinkNode: all MAVLink links of one vehicle = transport + codec + handler table +
stream table. The only place that knows all four; each stays unaware of the others.

- Received datagrams are parsed and handled at once, in the asyncio datagram callback.
- `poll()` (called by the app after each chunk of physics ticks) sends the streams due in
  sim time, STATUSTEXT for new vehicle events, and re-requests stalled mission items.
- Answers go to the source address on the link they came from; telemetry and STATUSTEXT
  go to every peer of every link.
"""
from __future__ import annotations

import collections
import logging
import time
from typing import Callable

from pymavlink.dialects.v20 import common as mav

from sitl.api import Event, Severity, VehicleView
from sitl.mavlink import handlers
from sitl.mavlink.codec import Decoder, Encoder
from sitl.mavlink.links import link_specs
from sitl.mavlink.mission_proto import MissionProtocol
from sitl.mavlink.params_proto import param_value
from sitl.mavlink.signing import SigningPolicy
from sitl.mavlink.streams import Streams
from sitl.mavlink.transport import Link

log = logging.getLogger("sitl.mavlink")

COMPID = 1                   # MAV_COMP_ID_AUTOPILOT1
STATUSTEXT_LEN = 50
PEER_EXPIRE_EVERY_S = 1.0    # [s] wall
MAX_EVENTS_QUEUED = 256
MAX_ERRORS_LOGGED = 20


class MavlinkNode:
    """``vehicle``: what the node reads and commands, through `sitl.api.VehicleView` only;
    ``cfg``: the config (``mavlink:`` section); ``instance``: port numbering."""

    def __init__(self, vehicle: VehicleView, cfg, instance: int,
                 signing_key: bytes | None = None, lockstep=None):
        self.vehicle = vehicle
        # sitl.lockstep.Lockstep when sim time waits for clients' grants: then link
        # liveness is judged in sim time alone (no wall times passed on), as in PX4 lockstep
        self.lockstep = lockstep
        self.cfg = cfg
        self.instance = instance
        self.sysid = int(vehicle.sysid)
        self.enc = Encoder(self.sysid, COMPID)
        self.dec = Decoder()
        # MAVLink 2 signing (optional): sign all we send, refuse unsigned state changes.
        self.signing = SigningPolicy(signing_key) if signing_key is not None else None
        if self.signing is not None:
            self.signing.configure_encoder(self.enc.mav)
        self.epoch_us = int(time.time() * 1e6)  # unix time at sim time 0 (SYSTEM_TIME)
        sec = cfg.section("mavlink")
        self.links = [Link(spec, sec["max_peers"], sec["peer_timeout"], self._on_datagram,
                           allow_remote=sec["allow_remote"])
                      for spec in link_specs(cfg, instance)]
        self.streams = Streams(self, rate_scale=sec["rate_scale"])
        for link in self.links:
            self.streams.add_link(link, vehicle.t_us)
        self.mission = MissionProtocol(self)
        self.table = handlers.table(self.mission)
        self._taps: list[Callable[[bytes, int], None]] = []
        self._events: collections.deque[Event] = collections.deque(maxlen=MAX_EVENTS_QUEUED)
        self._refusals = 0       # "refused" events seen (to avoid a duplicate STATUSTEXT)
        self._refusals_before = 0
        self._errors: dict[str, int] = {}
        self.bad_inputs = 0
        self._statustext_id = 0
        self._last_expire = time.monotonic()
        self.started = False
        vehicle.subscribe(self._on_event)
        p = vehicle.params.decl("MAV_SYS_ID")
        if p is not None and p.check(self.sysid) is None:
            vehicle.params.set("MAV_SYS_ID", self.sysid)  # report the identity in use
        # Values the vehicle changes itself (INJECT_FAILURE, a timed failure ending, ...) are
        # broadcast as PARAM_VALUE at the next poll, as PX4 does, so a GCS's parameter list
        # stays true. PARAM_SET echoes its own at once (params_proto.handle_set).
        self.params_changed: dict[str, None] = {}
        self.param_list_sent: dict[tuple, tuple] = {}  # (link, addr) -> (window start [s], n)
        vehicle.params.subscribe(self._on_param)

    # --- lifecycle --------------------------------------------------------------------
    async def start(self) -> None:
        for link in self.links:
            try:
                await link.open()
            except OSError as e:
                self.close()
                raise OSError(e.errno, f"MAVLink link {link.name}: cannot bind "
                                       f"{link.spec.bind_host}:{link.spec.local_port}: "
                                       f"{e.strerror}") from None
        self.started = True
        # SYS_STATUS before the first HEARTBEAT (MAVSDK's health reads it), both at once.
        for link in self.links:
            self.streams.due_now(link, ("SYS_STATUS", "HEARTBEAT"))
        self.poll()

    def close(self) -> None:
        for link in self.links:
            link.close()
        self.started = False

    def add_tap(self, fn: Callable[[bytes, int], None]) -> None:
        self._taps.append(fn)

    # --- per chunk ----------------------------------------------------------------------
    def poll(self) -> None:
        now = time.monotonic()
        if now - self._last_expire >= PEER_EXPIRE_EVERY_S:
            self._last_expire = now
            for link in self.links:
                link.peers.expire(now)
        self.mission.poll()
        if self.lockstep is None:  # link-loss timeouts also need wall time (clients send in it)
            self.vehicle.link_wall_time(now)
        if self.signing is not None:
            self.signing.refresh(self.enc.mav)
            line = self.signing.report(now)
            if line:
                self.statustext(Severity.WARNING, line)
        while self._events:
            self._send_event(self._events.popleft())
        if self.params_changed:
            names = list(self.params_changed)
            self.params_changed.clear()
            for name in names:
                self.broadcast(param_value(self.vehicle.params, name))
        self.streams.poll(self.vehicle.t_us, self._send_links)

    def _send_links(self, frames: list, links) -> None:
        # One frame per datagram, on purpose. PX4 packs several, but pymavlink's
        # mavutil reads a datagram per message parsed: at --speed max its buffer then grows
        # without bound and its view of sim time falls behind (tried: campaigns hung).
        for link in links:
            link.broadcast_many(frames)

    # --- sending ------------------------------------------------------------------------
    def encode(self, msg) -> bytes:
        data = self.enc.encode(msg)
        if self._taps:
            self._tap(data)
        return data

    def encode_args(self, cls, args) -> bytes:
        """`encode` of ``cls(*args)`` without building the message (telemetry streams)."""
        data = self.enc.encode_args(cls, args)
        if self._taps:
            self._tap(data)
        return data

    def _tap(self, frame: bytes) -> None:
        """Every frame sent or received goes to the taps (the .tlog), with the sim time."""
        t = self.vehicle.t_us
        for fn in self._taps:
            fn(frame, t)

    def reply(self, ctx, msg) -> None:
        ctx.link.send_to(self.encode(msg), ctx.addr)

    def broadcast(self, msg) -> None:
        data = self.encode(msg)
        for link in self.links:
            link.broadcast(data)

    def statustext(self, severity: Severity, text: str) -> None:
        """STATUSTEXT to every peer; texts over 50 chars go as MAVLink 2 chunks."""
        raw = text.encode("ascii", errors="replace")
        if len(raw) <= STATUSTEXT_LEN:
            self.broadcast(mav.MAVLink_statustext_message(int(severity), raw, 0, 0))
            return
        self._statustext_id = self._statustext_id % 65535 + 1
        chunks = [raw[i:i + STATUSTEXT_LEN] for i in range(0, len(raw), STATUSTEXT_LEN)]
        if len(chunks[-1]) == STATUSTEXT_LEN:
            chunks.append(b"")  # the terminating chunk
        for k, c in enumerate(chunks):
            self.broadcast(mav.MAVLink_statustext_message(int(severity), c,
                                                          self._statustext_id, k))

    # --- receiving ----------------------------------------------------------------------
    def _on_datagram(self, link, data: bytes, addr) -> None:
        bad0 = self.dec.bad
        msgs = self.dec.parse(data)
        self.bad_inputs += self.dec.bad - bad0
        if not msgs:
            return
        if link.heard(addr) and self.started:
            # First contact: a heartbeat at once speeds up discovery on listen links;
            # SYS_STATUS goes first, as at start-up (MAVSDK's health reads it).
            for name in ("SYS_STATUS", "HEARTBEAT"):
                link.send_to(self.encode(self.streams.build(name)), addr)
        for msg in msgs:
            if self._taps:
                self._tap(bytes(msg.get_msgbuf()))
            src = msg.get_srcSystem()
            if src == self.sysid and msg.get_srcComponent() == COMPID:
                continue  # our own frame looped back
            if self.signing is not None and not self.signing.accept(msg):
                continue
            h = self.table.get(msg.get_type())
            if h is None:
                continue
            ctx = handlers.Ctx(link, addr, src, msg.get_srcComponent())
            self._refusals_before = self._refusals
            try:
                h(self, msg, ctx)
            except Exception as e:  # never let one message stop the receive path
                self.log_error(msg.get_type(), e)
        # what the commander said while handling (refusal reasons ...) goes out now
        while self._events:
            self._send_event(self._events.popleft())

    def for_us(self, msg, ctx) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        return ts in (0, self.sysid) and tc in (0, COMPID)

    def count_bad(self, what: str) -> None:
        self.bad_inputs += 1

    def log_error(self, where: str, e: Exception) -> None:
        n = self._errors.get(where, 0) + 1
        self._errors[where] = n
        if n <= MAX_ERRORS_LOGGED:
            log.error("mavlink %s: %s: %s", where, type(e).__name__, e, exc_info=n == 1)

    # --- vehicle side ---------------------------------------------------------------------
    def _on_event(self, ev: Event) -> None:
        if ev.kind == "refused":
            self._refusals += 1
        self._events.append(ev)

    def _send_event(self, ev: Event) -> None:
        if ev.text:
            self.statustext(ev.severity, ev.text)
        if ev.kind == "mission_item_reached" and "seq" in ev.data:
            self.broadcast(mav.MAVLink_mission_item_reached_message(int(ev.data["seq"])))
            self.broadcast(self.streams.build("MISSION_CURRENT"))
        elif ev.kind == "home_set":   # PX4 publishes a new home at once, not at 0.5 Hz
            self.broadcast(self.streams.build("HOME_POSITION"))
        elif ev.kind in ("mission_complete", "mode"):
            self.broadcast(self.streams.build("MISSION_CURRENT"))

    def explain_refusal(self, reason: str) -> None:
        """STATUSTEXT for a refused request, unless the commander emitted a "refused" event
        for it (then it is already queued)."""
        if self._refusals > self._refusals_before:
            return
        self.statustext(Severity.WARNING, reason or "Request refused")

    def gcs_heartbeat(self, ctx, msg=None) -> None:
        """A GCS HEARTBEAT keeps the data link alive (with signing: only signed ones).
        The failsafe gets sim and wall time: clients send at wall-clock rates."""
        if self.signing is not None and msg is not None and not self.signing.authentic(msg):
            return
        self.vehicle.gcs_heartbeat(self._wall())

    def _wall(self) -> float | None:
        """Wall time [s] of an input's arrival; None in lockstep (sim time alone)."""
        return None if self.lockstep is not None else time.monotonic()

    def offboard_setpoint(self, sp) -> None:
        self.vehicle.offboard_setpoint(sp, self._wall())

    def manual_control(self, roll: float, pitch: float, yaw: float, throttle: float) -> None:
        self.vehicle.manual_control(roll, pitch, yaw, throttle, self._wall())

    def _on_param(self, name: str, _value) -> None:
        self.params_changed.setdefault(name)
