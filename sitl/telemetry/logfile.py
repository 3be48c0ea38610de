"""The file handling every run log shares: whole-record writes, a periodic flush, one line
on a write error, a byte cap for the whole run, and a close that never raises.

A writer (`TruthCsv`, `EventCsv`, `TlogWriter`, ...) subclasses `LogFile` and calls
``self.put(record)`` with one *whole* record (str for text logs, bytes for binary ones).
Records are kept in memory and written to the file with one ``os.write`` of whole
records, so a ``kill -9`` at any moment leaves every file ending on a record boundary
(the kernel keeps what was written when the process dies). When:
- ``write_through`` (the events log): at once, every record;
- else when ``BUFFER_BYTES`` are pending, and at every `LogSet.poll` that finds the last
  flush ``FLUSH_PERIOD_S`` of wall time old (the app polls after every loop iteration).

Errors: an OSError while opening or writing stops *that* log (it is truncated back to its
last whole record when it can be, and closed); one line goes to the `LogSet`'s ``warn``
(the app prints it and sends it as STATUSTEXT); the vehicle and the other logs go on.
Cap: a `LogSet` with ``max_bytes`` stops every log of the run before the record that would
pass the cap, with one line. `LogSet.close` closes each log independently.
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Callable

BUFFER_BYTES = 1 << 16     # [B] pending data written at once beyond this
FLUSH_PERIOD_S = 0.25      # [s wall] pending data is at most this old (+ one loop iteration)


def _stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


class LogSet:
    """The logs of one run: shared byte cap, periodic flush, one line per problem."""

    def __init__(self, max_bytes: int = 0, warn: Callable[[str], None] = _stderr,
                 clock: Callable[[], float] = time.monotonic):
        self.max_bytes = int(max_bytes)       # 0 = no cap
        self.left = self.max_bytes if self.max_bytes > 0 else 1 << 62   # [B] under the cap
        self.warn = warn
        self.clock = clock
        self.files: list[LogFile] = []
        self.capped = False
        self.errors = 0
        self._last_flush = clock()

    def add(self, f: "LogFile") -> "LogFile":
        self.files.append(f)
        f.logs = self
        return f

    def poll(self, now: float | None = None) -> None:
        """Flush every log whose data is ``FLUSH_PERIOD_S`` old (call once per loop)."""
        now = self.clock() if now is None else now
        if now - self._last_flush < FLUSH_PERIOD_S:
            return
        self._last_flush = now
        for f in self.files:
            if f._n:
                f.flush()

    def cap_reached(self) -> None:
        if self.capped:
            return
        self.capped = True
        for f in self.files:
            f._stop()
        self.warn(f"sitl: logs stopped: the run's log cap of {self.max_bytes / 1e6:g} MB "
                  "is reached (--log-max-mb / log.max_mb); the vehicle flies on")

    def close(self) -> None:
        """Flush and close every log; one failing log does not keep the others open."""
        for f in self.files:
            f.close()


class LogFile:
    """One log file of a run. ``what`` names it in messages ("truth CSV", "tlog" ...)."""

    logs: LogSet | None = None

    def __init__(self, path: str | Path, what: str, *, binary: bool,
                 logs: LogSet | None = None, write_through: bool = False):
        self.path = Path(path)
        self.what = what
        self.binary = binary
        self.write_through = write_through
        self.size = 0                 # [B] written to the file (whole records)
        self.failed: str | None = None
        self._buf: list = []
        self._n = 0                   # [B] pending in _buf
        (logs or LogSet()).add(self)
        try:
            self._fd: int | None = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC
                                           | getattr(os, "O_CLOEXEC", 0), 0o644)
        except OSError as e:
            self._fd = None
            self._fail(e, truncate=False)

    @property
    def open(self) -> bool:
        return self._fd is not None

    def put(self, record) -> None:
        """Queue one whole record (str or bytes, as the file's kind)."""
        if self._fd is None:
            return
        self._buf.append(record)
        self._n += len(record)
        if self.write_through or self._n >= BUFFER_BYTES:
            self.flush()

    def flush(self) -> None:
        """Write what is pending (whole records only; cut at the run's cap)."""
        if self._fd is None or not self._buf:
            return
        buf, self._buf, self._n = self._buf, [], 0
        data = "".join(buf).encode() if not self.binary else b"".join(buf)
        logs = self.logs
        capped = len(data) > logs.left
        if capped:  # only the records that fit under the cap
            fit, n = [], 0
            for r in buf:
                k = len(r.encode()) if not self.binary else len(r)
                if n + k > logs.left:
                    break
                fit.append(r)
                n += k
            data = "".join(fit).encode() if not self.binary else b"".join(fit)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(self._fd, view):]
        except OSError as e:
            self._fail(e)
            return
        self.size += len(data)
        logs.left -= len(data)
        if capped:
            logs.cap_reached()

    def _fail(self, e: OSError, truncate: bool = True) -> None:
        """Stop this log after an error, with one line; keep the file whole."""
        self.failed = e.strerror or str(e)
        if self._fd is not None and truncate:
            try:
                os.ftruncate(self._fd, self.size)  # drop a partly written record
            except OSError:
                pass
        self._stop()
        logs = self.logs
        logs.errors += 1
        logs.warn(f"sitl: log stopped: {self.what} {self.path}: {self.failed} "
                  "(the vehicle flies on; the other logs continue)")

    def _stop(self) -> None:
        self._buf, self._n = [], 0
        fd, self._fd = self._fd, None
        if fd is not None:
            try:
                os.close(fd)
            except OSError:
                pass

    def close(self) -> None:
        """Write what is pending and close. Idempotent; never raises."""
        if self._fd is None:
            return
        self.flush()
        self._stop()
