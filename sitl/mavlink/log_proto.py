"""Log download over MAVLink, as PX4 serves it (mavlink_log_handler):

- LOG_REQUEST_LIST (start, end): the stored ULogs are listed afresh, ids 0 .. n-1 oldest
  first; the range is clamped to the last id; one LOG_ENTRY per id (size [B], time_utc
  [s], num_logs, last_log_num). With no logs: one LOG_ENTRY with num_logs 0.
- LOG_REQUEST_DATA (id, ofs, count): ignored before a list and for an id beyond the list
  (PX4 answers nothing); else LOG_DATA of up to 90 bytes each from ofs, count bytes at
  most, up to the size listed; a short (< 90) or empty LOG_DATA ends the answer; an
  offset at or past the end gets one LOG_DATA with count 0.
- LOG_REQUEST_END: stops sending, forgets the list. LOG_ERASE: the same, and deletes the
  stored logs (not the one being written; with signing it must be signed).

Answers go to the requester. The data are sent from `poll` (after each chunk of ticks,
after the streams), paced at `RATE_BPS` of wall time and stopped while the socket has a
backlog, as PX4 sends from its stream loop while the transmit buffer has room: a
download never delays a heartbeat. The logs come from a `LogSource` (the app sets
``source``, `sitl.telemetry.ulog_logger.FlightUlog`); without one there are none.
"""
from __future__ import annotations

import struct
import time
from pathlib import Path
from typing import Protocol

from pymavlink.dialects.v20 import common as mav

DATA_LEN = 90                 # [B] LOG_DATA payload
RATE_BPS = 8_000_000          # [B/s wall] download pace
MAX_BURST = 64 * 1024         # [B] at most this much per poll (a chunk after a stall)
MAX_POLL_S = 0.003            # [s CPU] at most this long sending per poll (a chunk of MAVSDK)
_LOG_DATA = mav.MAVLink_log_data_message
_LOG_ENTRY = mav.MAVLink_log_entry_message
_DATA_HDR = struct.Struct("<IHB")     # LOG_DATA wire order: ofs, id, count, then data[90]


class LogSource(Protocol):
    def entries(self) -> list[tuple[Path, int, int]]: ...   # (path, size [B], time_utc [s])
    def erase(self) -> int: ...


class LogProtocol:
    """The log handler of one node (``node``: `sitl.mavlink.node.MavlinkNode`)."""

    def __init__(self, node):
        self.node = node
        self.source: LogSource | None = None
        self._list: list[tuple[Path, int, int]] | None = None
        self._listing: tuple | None = None     # (ctx, next id, last id)
        self._send: dict | None = None         # ctx, id, ofs, remaining, file
        self._last_wall = time.monotonic()
        self._budget = 0.0
        self.sent_bytes = 0
        self.busy_s = 0.0        # [s wall] from each data request to its last piece sent

    def handlers(self) -> dict:
        return {"LOG_REQUEST_LIST": self.request_list, "LOG_REQUEST_DATA": self.request_data,
                "LOG_REQUEST_END": self.request_end, "LOG_ERASE": self.erase}

    # --- requests ----------------------------------------------------------------------
    def request_list(self, node, msg, ctx) -> None:
        if not node.for_us(msg, ctx):
            return
        self._stop_data()
        self._list = self.source.entries() if self.source is not None else []
        n = len(self._list)
        if n == 0:
            self._listing = (ctx, 0, 0)
            return
        first = min(msg.start, n - 1)
        last = min(msg.end, n - 1)
        self._listing = (ctx, first, max(first, last))

    def request_data(self, node, msg, ctx) -> None:
        if not node.for_us(msg, ctx) or self._list is None:
            return
        if msg.id >= len(self._list):
            return                              # PX4: no answer
        self._listing = None
        path, size, _t = self._list[msg.id]
        s = self._send
        if s is None or s["id"] != msg.id:
            self._stop_data()
            try:
                f = open(path, "rb")
            except OSError:
                return
            s = self._send = {"id": msg.id, "file": f}
        s["ctx"] = ctx
        s["ofs"] = msg.ofs
        s["remaining"] = 0 if msg.ofs >= size else min(size - msg.ofs, msg.count)
        if not s.get("active"):
            s["t_req"] = time.perf_counter()
        s["active"] = True
        self.poll()     # the first pieces now: a client asking chunk by chunk waits less

    def request_end(self, node, msg, ctx) -> None:
        if not node.for_us(msg, ctx):
            return
        self._stop_data()
        self._list = None
        self._listing = None

    def erase(self, node, msg, ctx) -> None:
        if not node.for_us(msg, ctx):
            return
        self.request_end(node, msg, ctx)
        if self.source is not None:
            self.source.erase()

    def _stop_data(self) -> None:
        if self._send is not None:
            self._send["file"].close()
            self._send = None

    # --- sending, paced ----------------------------------------------------------------
    def poll(self) -> None:
        try:
            self._poll()
        except Exception as e:  # a vanished file, a bug: the transfer ends, the node goes on
            self.node.log_error("log download", e)
            self._stop_data()
            self._listing = None

    def _poll(self) -> None:
        now = time.monotonic()
        self._budget = min(MAX_BURST, self._budget + (now - self._last_wall) * RATE_BPS)
        self._last_wall = now
        if self._listing is not None:
            self._send_entries()
        s = self._send
        if s is not None and s.get("active"):
            self._send_data(s)

    def _send_entries(self) -> None:
        ctx, i, last = self._listing
        n = len(self._list)
        while self._budget > 0 and i <= last:
            if n == 0:
                msg = _LOG_ENTRY(0, 0, 0, 0, 0)
            else:
                _p, size, t_utc = self._list[i]
                msg = _LOG_ENTRY(i, n, last, t_utc & 0xFFFFFFFF, size & 0xFFFFFFFF)
            self.node.reply(ctx, msg)
            self._budget -= 32
            i += 1
        self._listing = None if i > last else (ctx, i, last)

    def _send_data(self, s: dict) -> None:
        node, ctx, f = self.node, s["ctx"], s["file"]
        link, addr = ctx.link, ctx.addr
        cpu = time.thread_time      # CPU, not wall: a busy machine must not cut a chunk
        c0 = cpu()
        # whole pieces for every frame the budget allows: a short piece ends the answer,
        # so only the end of the file may give one
        want = int(min((int(self._budget) // (DATA_LEN + 12) + 1) * DATA_LEN, s["remaining"]))
        f.seek(s["ofs"])
        block = f.read(want) if want > 0 else b""
        i = 0
        clock = time.perf_counter
        n = 0
        while self._budget > 0:
            n += 1
            if not n & 7 and cpu() - c0 > MAX_POLL_S:
                break                        # enough for this poll
            data = block[i:i + DATA_LEN]
            k = len(data)
            ofs = s["ofs"]
            frame = node.encode_payload(
                _LOG_DATA, _DATA_HDR.pack(ofs, s["id"], k) + data.ljust(DATA_LEN, b"\0"),
                (s["id"], ofs, k, list(data.ljust(DATA_LEN, b"\0"))))
            if not link.send_bulk(frame, addr):
                link.send_to(frame, addr)    # the transport queues it; stop until then
                self._budget = 0
            i += k
            s["ofs"] = ofs + k
            s["remaining"] -= k
            self._budget -= k + 12
            self.sent_bytes += k
            if k < DATA_LEN or s["remaining"] <= 0:
                s["active"] = False          # a short or empty piece ends the answer
                self.busy_s += clock() - s["t_req"]
                return
