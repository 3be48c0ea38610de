"""UDP transport of the MAVLink links: asyncio datagram endpoints, a bounded peer table per
link, ICMP tolerance. Bytes only: no MAVLink knowledge here.

A link is bound to a local port and has
- optionally a fixed default remote (``out`` links, as PX4 SITL: the client may start
  after the vehicle, so "port unreachable" ICMP errors are expected and ignored), and
- learned peers: every source address an accepted frame came from (answers go back to
  the source). The table is bounded (the longest silent evicted, never one heard in the
  last `PEER_PROTECT_S`) and forgets peers silent for ``peer_timeout`` seconds of wall
  time (client retries are in wall time).

A fixed remote on this machine that no socket is bound to (Linux: ``/proc/net/udp``,
read at most every `LISTENERS_EVERY_S`) gets nothing until one is: the kernel would
drop those datagrams anyway, and each costs a syscall and an ICMP error. A client that
starts listening on it gets the streams within `LISTENERS_EVERY_S` of wall time.
"""
from __future__ import annotations

import asyncio
import ipaddress
import logging
import socket
import time
from dataclasses import dataclass, field
from typing import Callable

Addr = tuple  # (host, port) as asyncio reports it

# Named limits.
MAX_DATAGRAM = 2048        # [bytes] larger datagrams are not MAVLink from a sane client
SEND_BUFFER_LIMIT = 1 << 20  # [bytes] drop telemetry when the socket backlog exceeds this
RECV_BUFFER = 1 << 20        # [bytes] SO_RCVBUF asked for (the kernel may cap it)
PEER_PROTECT_S = 5.0         # [s wall] a peer heard this recently is never evicted
LISTENERS_EVERY_S = 0.25     # [s wall] how old the list of bound UDP ports may be
_PROC_UDP = ("/proc/net/udp", "/proc/net/udp6")
_bound: tuple[float, frozenset | None] = (-1e9, None)   # (when read, ports), all links


def is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def bound_udp_ports(now: float | None = None) -> frozenset | None:
    """The local ports of every UDP socket of this network namespace (any address), at
    most `LISTENERS_EVERY_S` old; None where the system does not tell (not Linux)."""
    global _bound
    now = time.monotonic() if now is None else now
    if now - _bound[0] < LISTENERS_EVERY_S:
        return _bound[1]
    ports: set[int] | None = set()
    try:
        for name in _PROC_UDP:
            with open(name, "rb") as f:
                next(f, None)                     # the header line
                for line in f:
                    local = line.split(None, 2)[1]        # hex address:port
                    ports.add(int(local[local.rindex(b":") + 1:], 16))
    except (OSError, ValueError, IndexError):
        ports = None
    _bound = (now, None if ports is None else frozenset(ports))
    return _bound[1]


@dataclass
class LinkSpec:
    """Static description of one link (from the config)."""

    name: str
    bind_host: str
    local_port: int                 # 0 = ephemeral
    remote: Addr | None = None      # fixed default peer (never forgotten), or None
    rates: dict[str, float] = field(default_factory=dict)  # message name -> Hz overrides


def bind_socket(spec: LinkSpec) -> socket.socket:
    """A non-blocking UDP socket bound to the link's local port. OSError (errno kept)
    names the link and the address."""
    family = socket.AF_INET6 if ":" in spec.bind_host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_DGRAM)
    try:  # room for bursts (MAVProxy's parallel mission requests, param floods)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECV_BUFFER)
    except OSError:
        pass
    try:
        sock.bind((spec.bind_host, spec.local_port))
    except OSError as e:
        sock.close()
        raise OSError(e.errno, f"MAVLink link {spec.name}: cannot bind {spec.bind_host}:"
                               f"{spec.local_port}: {e.strerror}") from None
    sock.setblocking(False)
    return sock


class PeerTable:
    """Bounded set of peer addresses with last-heard wall times."""

    def __init__(self, max_peers: int, timeout_s: float, fixed: Addr | None = None):
        self.max_peers = max_peers
        self.timeout_s = timeout_s
        self.fixed = fixed
        self.fixed_live = True   # False while nothing listens at the fixed remote
        self._last: dict[Addr, float] = {}
        self.refused = 0   # newcomers turned away by a full table of live peers

    def heard(self, addr: Addr, now: float | None = None) -> bool:
        """Note an accepted frame from ``addr``; True if it is a peer we did not know. A
        full table makes room by evicting the peer silent longest, unless even that one
        was heard in the last `PEER_PROTECT_S`: then the newcomer gets no slot (a sweep of
        fresh source ports cannot push out live clients). The fixed remote is never
        evicted (it is always a destination anyway)."""
        now = time.monotonic() if now is None else now
        last = self._last
        if addr in last:
            last[addr] = now
            return False
        if len(last) >= self.max_peers:
            fixed = self.fixed
            oldest = min((a for a in last if a != fixed), key=last.__getitem__, default=None)
            if oldest is None or now - last[oldest] < PEER_PROTECT_S:
                self.refused += 1
                return False
            del last[oldest]
        last[addr] = now
        return addr != self.fixed

    def expire(self, now: float | None = None) -> None:
        now = time.monotonic() if now is None else now
        for a in [a for a, t in self._last.items() if now - t > self.timeout_s]:
            del self._last[a]

    def addresses(self) -> list[Addr]:
        """Where telemetry goes: the peers heard, and the fixed remote while it listens."""
        out = list(self._last)
        if self.fixed is not None and self.fixed_live and self.fixed not in self._last:
            out.append(self.fixed)
        return out

    def check_fixed(self, now: float | None = None) -> bool:
        """Note whether a socket of this machine is bound to the fixed remote's port (a
        remote elsewhere, or a system that does not tell: always assumed listening). True
        when one has just begun to listen there (a new listener, as a peer first heard)."""
        f = self.fixed
        if f is None or not is_loopback(f[0]):
            return False
        ports = bound_udp_ports(now)
        live = ports is None or f[1] in ports
        began, self.fixed_live = live and not self.fixed_live, live
        return began

    def __len__(self) -> int:
        return len(self.addresses())


class _Protocol(asyncio.DatagramProtocol):
    def __init__(self, link: "Link"):
        self.link = link

    def datagram_received(self, data: bytes, addr) -> None:
        self.link._received(data, addr)

    def error_received(self, exc: Exception) -> None:
        # ICMP port unreachable (ECONNREFUSED) and friends: the peer is not listening yet.
        self.link.errors += 1

    def connection_lost(self, exc) -> None:
        pass


class Link:
    """One UDP link. ``on_datagram(link, data, addr)`` is called for every accepted
    datagram, synchronously in the event loop's callback (lowest latency). The receiver
    calls `heard` once the datagram proved to be MAVLink, which makes the source a peer
    (garbage from a port scan does not earn a telemetry stream)."""

    def __init__(self, spec: LinkSpec, max_peers: int, peer_timeout_s: float,
                 on_datagram: Callable[["Link", bytes, Addr], None],
                 allow_remote: bool = False, sock: socket.socket | None = None):
        self.spec = spec
        self.name = spec.name
        self.peers = PeerTable(max_peers, peer_timeout_s, spec.remote)
        self.on_datagram = on_datagram
        self.allow_remote = allow_remote
        self.transport: asyncio.DatagramTransport | None = None
        self._sock: socket.socket | None = None   # the transport's socket (fast send path)
        self._presock = sock   # bound before the link opened (`bind_socket`), or None
        # Test hook / tap: if set, called instead of the socket (protocol tests, no sockets).
        self.sink: Callable[[bytes, Addr], None] | None = None
        self.errors = 0
        self.rx_exceptions = 0
        self.dropped = 0
        self.rx = 0
        self.tx = 0

    async def open(self) -> None:
        loop = asyncio.get_running_loop()
        sock, self._presock = self._presock or bind_socket(self.spec), None
        self.transport, _ = await loop.create_datagram_endpoint(
            lambda: _Protocol(self), sock=sock)
        self._sock = sock

    def _received(self, data: bytes, addr: Addr) -> None:
        if not self.allow_remote and not is_loopback(addr[0]):
            self.dropped += 1
            return
        if len(data) > MAX_DATAGRAM:
            self.dropped += 1
            return
        self.rx += 1
        addr = (addr[0], addr[1])
        try:
            self.on_datagram(self, data, addr)
        except Exception as e:  # the receive path must never die; handlers log their own errors
            self.errors += 1
            self.rx_exceptions += 1
            if self.rx_exceptions <= 5:  # visible (the soak counts them), never a flood
                logging.getLogger("sitl.mavlink").error(
                    "mavlink receive: %s: %s", type(e).__name__, e, exc_info=True)

    @property
    def sock(self) -> socket.socket | None:
        """The bound socket (to poll it for waiting datagrams), None when closed."""
        return self._sock if self.transport is not None else None

    def heard(self, addr: Addr) -> bool:
        """Note a valid datagram from ``addr``; True if it is a new peer."""
        return self.peers.heard(addr)

    def send_to(self, data: bytes, addr: Addr) -> None:
        if self.sink is not None:
            self.sink(data, addr)
            self.tx += 1
            return
        t = self.transport
        if t is None or t.is_closing():
            return
        if t.get_write_buffer_size() > SEND_BUFFER_LIMIT:
            self.dropped += 1
            return
        try:
            t.sendto(data, addr)
            self.tx += 1
        except (OSError, ValueError, RuntimeError):
            self.errors += 1

    def send_bulk(self, data: bytes, addr: Addr) -> bool:
        """`send_to` for bulk data (a log download): straight to the socket while nothing
        is queued; False when the socket is full (the caller waits for the next poll)."""
        t = self.transport
        if self.sink is not None or t is None or t.is_closing() or t.get_write_buffer_size():
            if t is not None and not t.is_closing() and t.get_write_buffer_size():
                return False
            self.send_to(data, addr)
            return True
        try:
            self._sock.sendto(data, addr)
            self.tx += 1
        except (BlockingIOError, InterruptedError):
            return False
        except (OSError, ValueError):
            self.errors += 1
        return True

    def broadcast(self, data: bytes) -> None:
        """Send to every current peer of this link (fixed remote included)."""
        t = self.transport
        if self.sink is not None or t is None or t.is_closing() or t.get_write_buffer_size():
            for a in self.peers.addresses():
                self.send_to(data, a)
            return
        # Nothing queued in the transport: straight to the socket, as the transport's own
        # sendto does first (telemetry at --speed max is thousands of datagrams a second).
        sock = self._sock
        for a in self.peers.addresses():
            try:
                sock.sendto(data, a)
                self.tx += 1
            except (BlockingIOError, InterruptedError):
                self.send_to(data, a)   # the transport queues it and keeps the order
            except (OSError, ValueError):
                self.errors += 1

    def broadcast_many(self, frames: list) -> None:
        """`broadcast` of each of ``frames`` in order, one datagram each: the telemetry of
        one poll. The loop over addresses and frames runs here, straight to the socket
        while the transport has nothing queued (no call per frame)."""
        t = self.transport
        if self.sink is not None or t is None or t.is_closing() or t.get_write_buffer_size():
            for data in frames:
                self.broadcast(data)
            return
        sendto = self._sock.sendto
        for a in self.peers.addresses():
            for k, data in enumerate(frames):
                try:
                    sendto(data, a)
                except (BlockingIOError, InterruptedError):
                    for rest in frames[k:]:   # the transport queues them, in order
                        self.send_to(rest, a)
                    break
                except (OSError, ValueError):
                    self.errors += 1
                    continue
                self.tx += 1

    def close(self) -> None:
        if self.transport is not None:
            self.transport.close()
            self.transport = None
        if self._presock is not None:
            self._presock.close()
            self._presock = None


def datagram_waiting(links) -> bool:
    """True when a datagram (not an ICMP error: those make a socket readable too) waits in
    one of the ``links``' sockets."""
    for link in links:
        sock = link.sock
        if sock is None:
            continue
        try:
            if sock.recv(1, socket.MSG_PEEK | socket.MSG_DONTWAIT):
                return True
        except (BlockingIOError, InterruptedError):
            pass
        except OSError:   # a pending ICMP error, now taken: not a datagram
            pass
    return False
