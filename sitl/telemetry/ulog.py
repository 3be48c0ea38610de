"""ULog, PX4's flight log format (docs.px4.io "ULog File Format"), written from scratch.

A file is a 16-byte header (magic ``ULog\\x01\\x12\\x35``, version 1, start time [us])
and then messages, each ``uint16 msg_size, uint8 msg_type`` + payload (little endian,
packed: no padding):

- definitions: ``B`` flag bits (first message: 8 compat, 8 incompat bytes, 3 appended
  offsets, all zero here), ``F`` formats (``name:type field;type field;...``), ``I``
  info (``key_len, "type name", value``), ``P`` initial parameters (``int32_t`` /
  ``float``);
- data: ``A`` subscriptions (``multi_id, msg_id, name``), ``D`` data (``msg_id`` +
  the packed fields, a ``uint64_t timestamp`` [us] first), ``L`` logged strings
  (``log_level`` as the ASCII digit of the kernel level, timestamp, text), ``P`` a
  parameter changed in flight (PX4 writes the same message in the data section), ``S``
  sync markers.

Timestamps are the vehicle's sim time since its start [us] (PX4: time since boot).
`Topic` compiles a field list once into the ULog format string and one `struct.Struct`
that packs the message header and the fields in a single call (the hot path).
"""
from __future__ import annotations

import struct
from pathlib import Path

from sitl.telemetry.logfile import LogFile

MAGIC = b"ULog\x01\x12\x35"
VERSION = 1
SYNC_MAGIC = bytes((0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12))
#: ULog field type -> struct code
TYPES = {"uint64_t": "Q", "int64_t": "q", "uint32_t": "I", "int32_t": "i", "uint16_t": "H",
         "int16_t": "h", "uint8_t": "B", "int8_t": "b", "float": "f", "double": "d",
         "bool": "?", "char": "c"}
_HDR = struct.Struct("<HB")
_MAX_MSG = 0xFFFF


class Topic:
    """One message format: ``name`` and ``fields`` [(ULog type, field name)], a type may
    carry an array size (``"float[4]"``); the first field is ``uint64_t timestamp``."""

    def __init__(self, name: str, fields: list[tuple[str, str]]):
        if not fields or fields[0] != ("uint64_t", "timestamp"):
            raise ValueError(f"{name}: the first field must be uint64_t timestamp")
        self.name = name
        self.fields = tuple(fields)
        codes = []
        self.n_values = 0
        for typ, _ in fields:
            base, _, rest = typ.partition("[")
            n = int(rest[:-1]) if rest else 1
            codes.append(f"{n}{TYPES[base]}" if rest else TYPES[base])
            self.n_values += n
        self.body = struct.Struct("<" + "".join(codes))
        self.format = f"{name}:" + "".join(f"{t} {n};" for t, n in fields)
        self.msg_size = 2 + self.body.size       # msg_id + fields
        # header (size, 'D', msg_id) and fields in one pack
        self.packer = struct.Struct("<HBH" + "".join(codes))

    def field_names(self) -> list[str]:
        """Column names as pyulog gives them (arrays as ``name[i]``)."""
        out = []
        for typ, name in self.fields:
            _, _, rest = typ.partition("[")
            out += [f"{name}[{i}]" for i in range(int(rest[:-1]))] if rest else [name]
        return out


def _msg(kind: str, payload: bytes) -> bytes:
    if len(payload) > _MAX_MSG:
        raise ValueError(f"ULog message {kind!r} too long ({len(payload)} bytes)")
    return _HDR.pack(len(payload), ord(kind)) + payload


def _key_value(typ: str, name: str, value: bytes) -> bytes:
    key = f"{typ} {name}".encode()
    if len(key) > 255:
        raise ValueError(f"ULog key too long: {key[:40]!r}")
    return bytes((len(key),)) + key + value


def info_payload(name: str, value) -> bytes:
    """An ``I`` message body: str -> char[len], bool/int -> int32_t (uint32_t if it does
    not fit), float -> float."""
    if isinstance(value, str):
        raw = value.encode()
        return _key_value(f"char[{len(raw)}]", name, raw)
    if isinstance(value, (bool, int)):
        v = int(value)
        if -(1 << 31) <= v < (1 << 31):
            return _key_value("int32_t", name, struct.pack("<i", v))
        return _key_value("uint32_t", name, struct.pack("<I", v & 0xFFFFFFFF))
    return _key_value("float", name, struct.pack("<f", float(value)))


def param_payload(name: str, value, is_int: bool) -> bytes:
    """A ``P`` message body: PX4 parameters are int32_t or float."""
    if is_int:
        return _key_value("int32_t", name, struct.pack("<i", int(value)))
    return _key_value("float", name, struct.pack("<f", float(value)))


class UlogWriter(LogFile):
    """Writes one .ulg: `definitions` (formats, info, parameters) once, then `subscribe`,
    `data`, `log`, `param_changed` in any order. Closed by `close()` (flushes)."""

    def __init__(self, path: str | Path, t0_us: int, logs=None):
        # the run's shared log handling (sitl.telemetry.logfile): whole-message writes, the
        # periodic flush, the run's cap and one line on a write error
        super().__init__(path, "ULog", binary=True, logs=logs)
        self._w = self.put
        self._w(MAGIC + bytes((VERSION,)) + struct.pack("<Q", int(t0_us)))
        self._w(_msg("B", bytes(16) + bytes(24)))
        self._ids: dict[str, int] = {}
        self.messages = 0

    def definitions(self, topics, info: dict, params: list[tuple[str, object, bool]]) -> None:
        """Formats of ``topics``, info messages ``{name: value}``, parameters
        [(name, value, is_int)]: the definitions section, before any data."""
        for t in topics:
            self._w(_msg("F", t.format.encode()))
        for k, v in info.items():
            self._w(_msg("I", info_payload(k, v)))
        for name, value, is_int in params:
            self._w(_msg("P", param_payload(name, value, is_int)))

    def subscribe(self, topic: Topic, multi_id: int = 0) -> int:
        """An ``A`` message; returns the msg_id to pass to `data`."""
        msg_id = len(self._ids)
        self._ids[topic.name] = msg_id
        self._w(_msg("A", struct.pack("<BH", multi_id, msg_id) + topic.name.encode()))
        return msg_id

    def data(self, topic: Topic, msg_id: int, values: tuple) -> None:
        """One ``D`` message: ``values`` flat in field order (arrays spread)."""
        if self._fd is not None:
            self._w(topic.packer.pack(topic.msg_size, 68, msg_id, *values))
            self.messages += 1

    def write_raw(self, msg: bytes) -> None:
        """A whole message packed by the caller (`Topic.packer`: the hot path)."""
        self._w(msg)
        self.messages += 1

    def log(self, level: int, t_us: int, text: str) -> None:
        """An ``L`` message: level 0 (emergency) .. 7 (debug), as MAV_SEVERITY."""
        if self._fd is not None:
            raw = text.encode("utf-8", errors="replace")[:1000]
            self._w(_msg("L", struct.pack("<BQ", 0x30 + (int(level) & 7), int(t_us)) + raw))

    def param_changed(self, name: str, value, is_int: bool) -> None:
        """A ``P`` message in the data section: a parameter changed in flight."""
        if self._fd is not None:
            self._w(_msg("P", param_payload(name, value, is_int)))

    def sync(self) -> None:
        if self._fd is not None:
            self._w(_msg("S", SYNC_MAGIC))

