"""MAVLink telemetry log (.tlog), the format QGroundControl, MAVProxy and pymavlink use.

Each record is an 8-byte big-endian unsigned timestamp [us since the Unix epoch] followed
by one raw MAVLink frame. The timestamp is ``wall time at launch + sim time``: files carry
real dates (as GCS logs do) and the spacing between records is sim time, so a log of a run
at --speed max replays at 1x.
"""
from __future__ import annotations

import struct
from pathlib import Path

from sitl.telemetry.logfile import BUFFER_BYTES, LogFile, LogSet

_TS = struct.Struct(">Q")


class TlogWriter(LogFile):
    """Append frames to ``path``; a `MavlinkNode` tap (``fn(frame, t_us)``)."""

    def __init__(self, path: str | Path, epoch0_us: int, logs: LogSet | None = None):
        super().__init__(path, "tlog", binary=True, logs=logs)
        self.epoch0_us = int(epoch0_us)
        self.frames = 0

    def write(self, frame: bytes, t_us: int) -> None:
        """Log one frame sent or received at sim time ``t_us`` [us]."""
        if self._fd is None:
            return
        rec = _TS.pack(self.epoch0_us + t_us) + frame
        self._buf.append(rec)          # `LogFile.put` inlined: one call less per frame
        self._n += len(rec)
        if self._n >= BUFFER_BYTES:
            self.flush()
        self.frames += 1

    __call__ = write
