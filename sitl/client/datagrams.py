"""Datagrams off the client's UDP socket, each with the wall time it arrived.

The kernel stamps each datagram's arrival (SO_TIMESTAMP, CLOCK_REALTIME, the clock of
``time.time()``), so a reply's window can start at the first datagram that came after the
request was sent, even when the client reads seconds of sim time behind (busy elsewhere,
or a loaded machine). Where the option is missing, a datagram's arrival is when it is read.
"""
from __future__ import annotations

import socket
import struct
import sys
import time

_SO_TIMESTAMP = getattr(socket, "SO_TIMESTAMP", 29 if sys.platform.startswith("linux") else None)
_TIMEVAL = struct.Struct("@ll")           # struct timeval: seconds, microseconds
_MAX_DATAGRAM = 65535


def stamp_arrivals(sock: socket.socket) -> bool:
    """Ask the kernel to stamp each datagram's arrival on ``sock``; False where it cannot."""
    if _SO_TIMESTAMP is None:
        return False
    try:
        sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMP, 1)
    except OSError:
        return False
    return True


def recv_stamped(sock: socket.socket, conn, stamped: bool) -> tuple[bytes, float]:
    """One datagram and its arrival [s, time.time()]; OSError (BlockingIOError) when none
    is queued. Its sender becomes where pymavlink's udpin ``conn`` sends to, as its own
    receive does."""
    arrived = None
    if stamped:
        data, anc, _flags, addr = sock.recvmsg(_MAX_DATAGRAM, 64)
        for level, kind, raw in anc:
            if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMP and len(raw) >= _TIMEVAL.size:
                sec, usec = _TIMEVAL.unpack_from(raw)
                arrived = sec + usec * 1e-6
    else:
        data, addr = sock.recvfrom(_MAX_DATAGRAM)
    now = time.time()
    if addr not in conn.clients:
        conn.clients.add(addr)
    conn.clients_last_alive[addr] = now
    return data, (now if arrived is None else arrived)
