"""MavlinkNode: all MAVLink links of one vehicle = transport + codec + handler table +
stream table. The only place that knows all four; each stays unaware of the others.

- Received datagrams are parsed and handled at once, in the asyncio datagram callback.
- `poll()` (called by the app after each chunk of physics ticks) sends the streams due in
  sim time, STATUSTEXT for new vehicle events, and re-requests stalled mission items.
- Answers go to the source address on the link they came from; telemetry and STATUSTEXT
  go to every peer of every link.
"""
from __future__ import annotations

import asyncio
import collections
import logging
import time
from typing import Callable

from pymavlink.dialects.v20 import common as mav

from sitl import failures
from sitl.api import Event, Severity, VehicleView
from sitl.mavlink import camera, failure_cmd, handlers, transport
from sitl.mavlink.codec import Decoder, Encoder
from sitl.mavlink.links import link_specs
from sitl.mavlink.log_proto import LogProtocol
from sitl.mavlink.mission_proto import MissionProtocol
from sitl.mavlink.params_proto import GATES, param_value
from sitl.mavlink.shell import Shell
from sitl.mavlink.streams import GREETING, Streams
from sitl.mavlink.transport import LISTENERS_EVERY_S, Link

log = logging.getLogger("sitl.mavlink")

COMPID = 1                   # MAV_COMP_ID_AUTOPILOT1
STATUSTEXT_LEN = 50
PEER_EXPIRE_EVERY_S = 1.0    # [s] wall
MAX_EVENTS_QUEUED = 256
MAX_ERRORS_LOGGED = 20
REFUSED_SUMMARY_S = 10.0     # [s wall] at most one "refused" summary line per period
ECHO_BATCH_S = 0.05          # [s wall] longest a PARAM_SET echo waits for more sets to batch


class MavlinkNode:
    """``vehicle``: what the node reads and commands, through `sitl.api.VehicleView` only;
    ``cfg``: the config (``mavlink:`` section); ``instance``: port numbering."""

    def __init__(self, vehicle: VehicleView, cfg, instance: int,
                 signing_key: bytes | None = None, sockets: list | None = None,
                 lockstep=None, first_seq: int = 0):
        self.vehicle = vehicle
        # sitl.lockstep.Lockstep when sim time waits for clients' grants: then link
        # liveness is judged in sim time alone (no wall times passed on), as in PX4 lockstep
        self.lockstep = lockstep
        self.cfg = cfg
        self.instance = instance
        self.sysid = int(vehicle.sysid)
        self.enc = Encoder(self.sysid, COMPID, first_seq)
        self.dec = Decoder()
        # MAVLink 2 signing (optional): sign all we send, refuse unsigned state changes.
        self.signing = None
        if signing_key is not None:
            from sitl.mavlink.signing import SigningPolicy  # only with a key
            self.signing = SigningPolicy(signing_key)
            self.signing.configure_encoder(self.enc.mav)
        self.epoch_us = int(time.time() * 1e6)  # unix time at sim time 0 (SYSTEM_TIME)
        sec = cfg.section("mavlink")
        specs = link_specs(cfg, instance)
        socks = sockets if sockets is not None else [None] * len(specs)  # from bind_links
        self.links = [Link(spec, sec["max_peers"], sec["peer_timeout"], self._on_datagram,
                           allow_remote=sec["allow_remote"], sock=sock)
                      for spec, sock in zip(specs, socks)]
        self.streams = Streams(self, rate_scale=sec["rate_scale"])
        for link in self.links:
            self.streams.add_link(link, vehicle.t_us)
        self.mission = MissionProtocol(self)
        self.camera = camera.CameraLink(self)       # the camera component (compid 100)
        self.streams.before_heartbeat = self.camera.heartbeat
        self.table = handlers.table(self.mission)
        self.logs = LogProtocol(self)      # log download (the app sets logs.source)
        self.shell = Shell(self)           # the MAVLink shell (SERIAL_CONTROL)
        self.table.update(self.logs.handlers(), SERIAL_CONTROL=self.shell.handle)
        self._taps: list[Callable[[bytes, int], None]] = []
        self._rx_taps: list[Callable[[bytes, int], None]] = []   # received frames only
        self._text_taps: list[Callable[[Severity, str], None]] = []
        self._events: collections.deque[Event] = collections.deque(maxlen=MAX_EVENTS_QUEUED)
        self._refusals = 0       # "refused" events seen (to avoid a duplicate STATUSTEXT)
        self._refusals_before = 0
        self._errors: dict[str, int] = {}
        self.bad_inputs = 0
        self._statustext_id = 0
        self._last_expire = time.monotonic()
        self._last_listeners = -1e9     # [s wall] fixed remotes checked (at once: start)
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
        self.param_list_global = [-1e9, 0]             # all peers: [window start [s], n]
        vehicle.params.subscribe(self._on_param)
        # --- issue 15: an echoed parameter is saved: echoes wait for the save ---
        self.save_params: Callable[[], object] | None = None  # set by the app (persist)
        self._echoes: list = []
        self._echo_since = 0.0   # [s wall] when the first pending echo was queued
        # --- issue 15: refused traffic counted, one summary line now and then ---
        self.rate_limited = 0
        self._refused_seen = 0
        self._last_summary = time.monotonic()

    # --- lifecycle --------------------------------------------------------------------
    async def start(self) -> None:
        for link in self.links:
            try:
                await link.open()
            except OSError:
                self.close()
                raise
        self.started = True
        # The GREETING at once, before the other streams: their first build is slower (the
        # first sensor sample imports numpy), and a client waits for the HEARTBEAT.
        for link in self.links:
            self.streams.due_now(link, GREETING)
        self.streams.poll(self.vehicle.t_us, self._send_links, only=frozenset(GREETING))
        self.poll()

    def close(self) -> None:
        for link in self.links:
            link.close()
        self.started = False

    def add_tap(self, fn: Callable[[bytes, int], None], received_only: bool = False) -> None:
        """``fn(frame, t_us)`` for every frame sent and received (the .tlog), or only the
        received ones (the ULog's vehicle_command: no telemetry frame reaches it)."""
        (self._rx_taps if received_only else self._taps).append(fn)

    def add_text_tap(self, fn: Callable[[Severity, str], None]) -> None:
        """``fn(severity, text)`` for every STATUSTEXT sent (the web console's replies)."""
        self._text_taps.append(fn)

    # --- per chunk ----------------------------------------------------------------------
    def poll(self) -> None:
        now = time.monotonic()
        if now - self._last_expire >= PEER_EXPIRE_EVERY_S:
            self._last_expire = now
            for link in self.links:
                link.peers.expire(now)
        if now - self._last_listeners >= LISTENERS_EVERY_S:
            self._last_listeners = now
            for link in self.links:     # (a protocol test's tap has no port to check)
                if link.sink is None and link.peers.check_fixed(now) and self.started:
                    self._greet(link, link.peers.fixed)    # a client began to listen there
        self.mission.poll()
        if self.lockstep is None:  # link-loss timeouts also need wall time (clients send in it)
            self.vehicle.link_wall_time(now)
        if self.signing is not None:
            self.signing.refresh(self.enc.mav)
            self.signing.refresh(self.camera.enc.mav)   # the camera component signs too
            line = self.signing.report(now)
            if line:
                self.statustext(Severity.WARNING, line)
        if now - self._last_summary >= REFUSED_SUMMARY_S:
            self._refused_summary(now)
        while self._events:
            self._send_event(self._events.popleft())
        if self.params_changed:
            names = list(self.params_changed)
            self.params_changed.clear()
            for name in names:
                self.broadcast(param_value(self.vehicle.params, name))
        self.streams.poll(self.vehicle.t_us, self._send_links)
        self.logs.poll()        # after the streams: a download never delays a heartbeat
        self.shell.poll()

    def _greet(self, link, addr) -> None:
        """The GREETING (`sitl.mavlink.streams`) to a new listener ``addr`` on ``link``."""
        for name in GREETING:
            link.send_to(self.encode(self.streams.build(name)), addr)

    def _send_links(self, frames: list, links) -> None:
        # One frame per datagram, as PX4 sends them (its UDP buffer holds one frame), on
        # purpose: pymavlink's mavutil reads a datagram per message parsed, so with several
        # per datagram its buffer grows without bound at --speed max (tried: campaigns hung).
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

    def encode_payload(self, cls, payload: bytes, args) -> bytes:
        """`encode_args` of a payload packed by the caller (`Encoder.encode_payload`)."""
        data = self.enc.encode_payload(cls, payload, args)
        if self._taps:
            self._tap(data)
        return data

    def _tap(self, frame: bytes, rx: bool = False) -> None:
        """Every frame sent or received (rx) to the taps, with the sim time."""
        t = self.vehicle.t_us
        for fn in self._taps + self._rx_taps if rx else self._taps:
            fn(frame, t)

    def reply(self, ctx, msg) -> None:
        ctx.link.send_to(self.encode(msg), ctx.addr)

    def broadcast(self, msg) -> None:
        data = self.encode(msg)
        for link in self.links:
            link.broadcast(data)

    def statustext(self, severity: Severity, text: str) -> None:
        """STATUSTEXT to every peer; texts over 50 chars go as MAVLink 2 chunks."""
        for fn in self._text_taps:
            fn(severity, text)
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
        admitted = False
        deaf = self.vehicle.failure_type(failures.MAVLINK_SIGNAL) != failures.OK
        for msg in msgs:
            src = msg.get_srcSystem()
            if src == self.sysid and msg.get_srcComponent() == COMPID:
                continue  # our own frame looped back
            sig = self.signing
            if sig is not None and not sig.accept(msg):
                continue  # refused: counted (and reported) by the policy, not logged
            if deaf and not failure_cmd.heard_while_deaf(msg):
                continue    # MAVLINK_SIGNAL failure: the vehicle hears nothing else
            if not admitted and (sig is None or sig.authentic(msg)):
                # A peer slot (telemetry) only for an address that sent a frame we accept
                # (with signing: a validly signed one), so a sweep cannot evict real peers.
                admitted = True
                if link.heard(addr) and self.started:
                    self._greet(link, addr)   # first contact: speeds up discovery
            gate = GATES.get(msg.get_type())
            if gate is not None and not gate(self, msg, link, addr):
                self.rate_limited += 1   # refused: counted (summary line), not logged
                continue
            if self._taps or self._rx_taps:
                self._tap(bytes(msg.get_msgbuf()), rx=True)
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
        camera.on_event(self, ev)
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

    def echo_saved(self, msg) -> None:
        """Broadcast the PARAM_VALUE ``msg`` of an accepted PARAM_SET once the saved
        parameters are on disk: the echoes of one event-loop iteration (a burst of sets)
        wait for one save, then go out in order. A user who saw the echo keeps the value
        through a kill -9. Without a save hook or a running loop: at once."""
        if self.save_params is None:
            self.broadcast(msg)
            return
        self._echoes.append(msg)
        if len(self._echoes) == 1:
            self._echo_since = time.monotonic()
            try:  # runs after the datagrams of this loop iteration are all handled
                asyncio.get_running_loop().call_soon(self._send_echoes)
            except RuntimeError:
                self._send_echoes()

    def _send_echoes(self) -> None:
        # A burst (a GCS uploading many parameters) is one save: while more datagrams wait
        # in a socket, handle them first (asyncio reads one per socket per iteration), for
        # at most ECHO_BATCH_S.
        if self._echoes and time.monotonic() - self._echo_since < ECHO_BATCH_S and transport.datagram_waiting(self.links):
            asyncio.get_running_loop().call_soon(self._send_echoes)
            return
        self.flush_echoes()

    def flush_echoes(self) -> None:
        """Save and send the PARAM_SET echoes waiting now (a lockstep grant calls it first:
        a barrier is answered after the echoes of the sets sent before it)."""
        if not self._echoes:
            return
        try:
            self.save_params()
        except Exception as e:  # the save reports its own errors; echo anyway
            self.log_error("param save", e)
        msgs, self._echoes = self._echoes, []
        for m in msgs:
            self.broadcast(m)

    def refused_counts(self) -> dict[str, int]:
        """Traffic refused since the start, by reason (never logged frame by frame)."""
        out = {"malformed": self.bad_inputs, "rate-limited": self.rate_limited,
               "no peer slot": sum(link.peers.refused for link in self.links)}
        if self.signing is not None:
            out.update(self.signing.refused)
        return out

    def _refused_summary(self, now: float) -> None:
        """One stderr line per REFUSED_SUMMARY_S when traffic was refused in it."""
        self._last_summary = now
        counts = self.refused_counts()
        total = sum(counts.values())
        if total == self._refused_seen:
            return
        new, self._refused_seen = total - self._refused_seen, total
        log.warning("sitl: sysid %d refused %d frames in the last %.0f s (since start: %s)",
                    self.sysid, new, REFUSED_SUMMARY_S,
                    ", ".join(f"{k} {v}" for k, v in counts.items() if v))

    def _on_param(self, name: str, _value) -> None:
        self.params_changed.setdefault(name)
