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


_HDR = struct.Struct("<BBBBBBBHB")
_CRC_EXTRA = [bytes((i,)) for i in range(256)]
_mcrf4xx = getattr(mav, "mcrf4xx", None)   # pymavlink's compiled CRC (fastcrc), if any


def _payload_only(mav_, crc_extra, payload, force_mavlink1=False):
    """Stands in for ``MAVLink_message._pack`` while `Encoder.encode` asks a message for
    its payload: the message's own ``pack`` orders and packs the fields."""
    return payload, crc_extra


def _args_packer(cls):
    """``pack(args) -> payload`` for message class ``cls``: its constructor arguments (in
    ``fieldnames`` order) packed as its own ``pack`` packs its attributes (wire order,
    arrays spread), without building the message object."""
    pos = {n: i for i, n in enumerate(cls.fieldnames)}
    kind = dict(zip(cls.fieldnames, cls.fieldtypes))
    parts = []
    for name, n in zip(cls.ordered_fieldnames, cls.array_lengths):
        i = pos[name]
        if n and kind[name] != "char":
            parts += [f"a[{i}][{k}]" for k in range(n)]
        else:
            parts.append(f"a[{i}]")
    ns = {"_p": cls.unpacker.pack}
    exec(f"def pack(a):\n    return _p({', '.join(parts)})\n", ns)
    return ns["pack"]


class Encoder:
    """Packs messages from (sysid, compid) as MAVLink 2 (signing: see signing.py, which
    configures ``self.mav``)."""

    def __init__(self, sysid: int, compid: int = 1, seq: int = 0):
        self.mav = MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.mav.seq = seq & 0xFF   # the first frame's sequence number
        self._packers: dict[type, object] = {}

    @property
    def sysid(self) -> int:
        return self.mav.srcSystem

    def encode(self, msg) -> bytes:
        """One frame for ``msg`` (a pymavlink message object); advances the sequence.
        Unsigned frames are framed here (the same bytes as pymavlink's ``pack``, at a
        fifth of its cost: telemetry at --speed max is thousands of frames a second);
        signed ones by pymavlink."""
        m = self.mav
        if m.signing.sign_outgoing or _mcrf4xx is None:
            buf = msg.pack(m)
            m.seq = (m.seq + 1) & 0xFF
            return bytes(buf)
        msg._pack = _payload_only
        try:
            payload, crc_extra = msg.pack(m)
        finally:
            del msg._pack
        return self._frame(msg._header.msgId, crc_extra, payload)

    def encode_args(self, cls, args) -> bytes:
        """`encode` of ``cls(*args)`` (same bytes), without building the message object
        when the frame is not signed: for the telemetry streams."""
        m = self.mav
        if m.signing.sign_outgoing or _mcrf4xx is None:
            return self.encode(cls(*args))
        pack = self._packers.get(cls)
        if pack is None:
            pack = self._packers[cls] = _args_packer(cls)
        return self._frame(cls.id, cls.crc_extra, pack(args))

    def encode_payload(self, cls, payload: bytes, args) -> bytes:
        """`encode_args` for a payload the caller packed in wire order (bulk data such as
        LOG_DATA, whose 90-byte array the generic packer spreads into 90 arguments);
        ``args`` build the message when the frame is signed."""
        if self.mav.signing.sign_outgoing or _mcrf4xx is None:
            return self.encode(cls(*args))
        return self._frame(cls.id, cls.crc_extra, payload)

    def _frame(self, msgid: int, crc_extra: int, payload: bytes) -> bytes:
        """Unsigned MAVLink 2 frame of a packed payload; advances the sequence."""
        m = self.mav
        # MAVLink 2 drops trailing zero bytes of the payload (at least one byte stays)
        plen = len(payload)
        if payload[plen - 1] == 0:
            payload = payload.rstrip(b"\0") or payload[:1]
            plen = len(payload)
        seq = m.seq
        body = _HDR.pack(253, plen, 0, 0, seq, m.srcSystem, m.srcComponent, msgid & 0xFFFF,
                         msgid >> 16) + payload
        crc = _mcrf4xx(_CRC_EXTRA[crc_extra], _mcrf4xx(body[1:], 0xFFFF))
        m.seq = (seq + 1) & 0xFF
        return body + crc.to_bytes(2, "little")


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
