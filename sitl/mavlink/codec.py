"""MAVLink 2 codec: pymavlink (common dialect) wrapped so that

- every outgoing message is encoded once (one sequence number) and the same bytes go to
  every link that wants it;
- every incoming datagram is parsed on its own (no parser state leaks from a truncated
  frame into the next datagram), v1 and v2 alike, never raising.

No sockets here: bytes in, messages out; messages in, bytes out.
"""
from __future__ import annotations

import struct

from pymavlink.dialects.v20 import common as mav

MAVLink = mav.MAVLink
MAVError = mav.MAVError

_F = struct.Struct("<f")
_I = struct.Struct("<i")


def int_to_float_bytewise(v: int) -> float:
    """PX4 PARAM_ENCODE_BYTEWISE: the int32's bytes reinterpreted as a float."""
    return _F.unpack(_I.pack(int(v)))[0]


def float_to_int_bytewise(f: float) -> int:
    """Inverse of `int_to_float_bytewise` (works for NaN bit patterns too)."""
    return _I.unpack(_F.pack(f))[0]


class Encoder:
    """Packs messages from (sysid, compid) as MAVLink 2 (signing: see signing.py, which
    configures ``self.mav``)."""

    def __init__(self, sysid: int, compid: int = 1):
        self.mav = MAVLink(None, srcSystem=sysid, srcComponent=compid)

    @property
    def sysid(self) -> int:
        return self.mav.srcSystem

    def encode(self, msg) -> bytes:
        """One frame for ``msg`` (a pymavlink message object); advances the sequence."""
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) & 0xFF
        return bytes(buf)


class Decoder:
    """Parses datagrams. ``bad`` counts frames dropped (bad prefix, CRC, length, unknown
    id). Signatures are not checked here but by the signing policy (signing.py)."""

    def __init__(self):
        self.mav = MAVLink(None)
        self.mav.robust_parsing = True
        self.bad = 0
        self.received = 0

    def _reset(self) -> None:
        m = self.mav
        m.buf = bytearray()
        m.buf_index = 0
        m.expected_length = mav.HEADER_LEN_V1 + 2
        m.have_prefix_error = False

    def parse(self, data: bytes) -> list:
        """All valid messages in one datagram (possibly none). Never raises."""
        self._reset()
        out = []
        try:
            msgs = self.mav.parse_buffer(data) or []
        except Exception:  # pymavlink may still raise on pathological input
            self.bad += 1
            msgs = []
        for m in msgs:
            if isinstance(m, (mav.MAVLink_bad_data, mav.MAVLink_unknown)):
                self.bad += 1
                continue
            out.append(m)
        self._reset()
        self.received += len(out)
        return out
