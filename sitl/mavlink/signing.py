"""MAVLink 2 message signing: the policy on top of pymavlink's frame format.

With ``--signing-key FILE`` every frame we send is signed (pymavlink signs when
``mav.signing.sign_outgoing`` is set; `SigningPolicy.configure_encoder` sets it up with a
wall-clock timestamp) and every received message that changes the vehicle must carry a
valid signature with a fresh timestamp:
- commands (COMMAND_LONG/INT) except pure read requests (REQUEST_MESSAGE ...),
- parameter writes, mission writes, mode changes, setpoints and sticks (`PROTECTED`).
Telemetry requests (PARAM_REQUEST_*, MISSION_REQUEST_*, PING, TIMESYNC ...) and
HEARTBEATs are answered unsigned; `authentic` tells whether a message was validly signed
(with signing on, only signed GCS heartbeats should count as a live data link).

Verification is done here on the raw frame, not by pymavlink's parser: pymavlink records
a stream's timestamp before it checks the signature, so a forged frame could block a real
stream, and its stream table has no size limit. Here only a verified frame updates the
stream table, which holds at most `MAX_STREAMS` entries (least recently used dropped).
Rules (MAVLink 2 signing spec): signature = first 6 bytes of
SHA-256(secret_key + frame without the signature); timestamp in 10 us units since
2015-01-01 UTC; per stream (link_id, sysid, compid) each timestamp must exceed the last
one (replays refused); a new stream must not be more than one minute behind our clock.

Refusals are counted by reason; `report` gives a STATUSTEXT line at most once per second.
"""
from __future__ import annotations

import hashlib
import time
from collections import OrderedDict
from pathlib import Path
from typing import Any, Callable

KEY_LEN = 32                 # [B] MAVLink 2 secret key
MAX_STREAMS = 256            # signed streams remembered (link_id, sysid, compid)
MAX_KEY_FILE_BYTES = 4096    # [B] larger key files are refused unread
NEW_STREAM_WINDOW = 6_000_000  # [10 us] = 60 s: how far behind our clock a new stream may be
FUTURE_WINDOW = 6_000_000      # [10 us] = 60 s: how far ahead of our clock a frame may be
REPORT_PERIOD = 1.0          # [s] at most one refusal STATUSTEXT per period
_EPOCH_2015 = 1420070400     # [s] Unix time of 2015-01-01 00:00:00 UTC
_SIGNED = 0x01               # MAVLINK_IFLAG_SIGNED
_SIG_LEN = 13                # link id (1) + timestamp (6) + signature (6)

# Message ids that change vehicle state: refused unless validly signed.
PROTECTED = frozenset({
    11,   # SET_MODE
    23,   # PARAM_SET
    38,   # MISSION_WRITE_PARTIAL_LIST
    39,   # MISSION_ITEM
    41,   # MISSION_SET_CURRENT
    44,   # MISSION_COUNT
    45,   # MISSION_CLEAR_ALL
    48,   # SET_GPS_GLOBAL_ORIGIN
    50,   # PARAM_MAP_RC
    69,   # MANUAL_CONTROL
    70,   # RC_CHANNELS_OVERRIDE
    73,   # MISSION_ITEM_INT
    75,   # COMMAND_INT
    76,   # COMMAND_LONG
    82,   # SET_ATTITUDE_TARGET
    84,   # SET_POSITION_TARGET_LOCAL_NED
    86,   # SET_POSITION_TARGET_GLOBAL_INT
    110,  # FILE_TRANSFER_PROTOCOL
    121,  # LOG_ERASE
    123,  # GPS_INJECT_DATA
    126,  # SERIAL_CONTROL (the MAVLink shell)
    139,  # SET_ACTUATOR_CONTROL_TARGET
    233,  # GPS_RTCM_DATA
    243,  # SET_HOME_POSITION
    256,  # SETUP_SIGNING
    323,  # PARAM_EXT_SET
})
_COMMAND_IDS = (75, 76)
# Commands that only ask for telemetry: answered unsigned.
READ_ONLY_COMMANDS = frozenset({
    410,  # MAV_CMD_GET_HOME_POSITION
    512,  # MAV_CMD_REQUEST_MESSAGE
    519,  # MAV_CMD_REQUEST_PROTOCOL_VERSION
    520,  # MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES
})

REASONS = ("unsigned", "bad signature", "replay", "stale", "future")


class SigningKeyError(Exception):
    """A key file problem; ``str(e)`` is one line naming the file and the reason."""


def load_key(path: str | Path) -> bytes:
    """Read a 32-byte secret: the raw 32 bytes, or 64 hex digits (whitespace ignored)."""
    p = Path(path)
    try:
        with open(p, "rb") as f:
            raw = f.read(MAX_KEY_FILE_BYTES + 1)
    except OSError as e:
        raise SigningKeyError(f"{p}: cannot read signing key: {e.strerror or e}") from None
    if len(raw) == KEY_LEN:
        return bytes(raw)
    text = b"".join(raw.split())
    if len(text) == 2 * KEY_LEN:
        try:
            return bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            pass
    raise SigningKeyError(f"{p}: signing key must be 32 raw bytes or 64 hex digits "
                          f"(got {len(raw)} bytes)")


def timestamp_now(clock: Callable[[], float] = time.time) -> int:
    """MAVLink signing timestamp for the wall clock [10 us since 2015-01-01 UTC]."""
    return max(0, int((clock() - _EPOCH_2015) * 100_000))


def _frame_fields(frame: bytes) -> tuple[int, int, int, int] | None:
    """(link_id, timestamp, sysid, compid) of a signed MAVLink 2 frame, else None."""
    if len(frame) < 12 + _SIG_LEN or frame[0] != 0xFD or not frame[2] & _SIGNED:
        return None
    if len(frame) != 10 + frame[1] + 2 + _SIG_LEN:
        return None
    ts = int.from_bytes(frame[-12:-6], "little")
    return frame[-13], ts, frame[5], frame[6]


class SigningPolicy:
    """Signing state of one vehicle (all its links share the key and the clock)."""

    def __init__(self, key: bytes, link_id: int = 0, max_streams: int = MAX_STREAMS,
                 clock: Callable[[], float] = time.time):
        if len(key) != KEY_LEN:
            raise ValueError(f"signing key must be {KEY_LEN} bytes, got {len(key)}")
        self.key = bytes(key)
        self.link_id = int(link_id) & 0xFF
        self.max_streams = int(max_streams)
        self.clock = clock
        self.timestamp = timestamp_now(clock)  # our clock: max(wall clock, verified stamps)
        self.streams: OrderedDict[tuple[int, int, int], int] = OrderedDict()
        self.refused = {r: 0 for r in REASONS}
        self.accepted_signed = 0
        self.updates = 0        # stream-table changes (for the saved state)
        self.sent_ts = 0        # last timestamp an encoder signed with (see `refresh`)
        self._reported_total = 0
        self._last_report_s: float | None = None

    # --- outgoing ---------------------------------------------------------------------------
    def configure_encoder(self, mav: Any) -> None:
        """Make a pymavlink ``MAVLink`` object sign what it packs, from our clock."""
        mav.signing.secret_key = self.key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = self.link_id
        mav.signing.timestamp = max(mav.signing.timestamp, self.now())

    def refresh(self, mav: Any) -> None:
        """Keep an encoder's timestamp at least at our clock (pymavlink only adds 1 per
        frame); call now and then (e.g. once per poll)."""
        mav.signing.timestamp = max(mav.signing.timestamp, self.now())
        self.sent_ts = mav.signing.timestamp

    def now(self) -> int:
        self.timestamp = max(self.timestamp, timestamp_now(self.clock))
        return self.timestamp

    # --- incoming ---------------------------------------------------------------------------
    def verify(self, frame: bytes) -> str | None:
        """None if ``frame`` (a whole MAVLink frame) is validly signed and fresh, else the
        reason: "unsigned", "bad signature", "replay" or "stale"."""
        f = _frame_fields(frame)
        if f is None:
            return "unsigned"
        link_id, ts, sysid, compid = f
        sig = hashlib.sha256(self.key + bytes(frame[:-6])).digest()[:6]
        if sig != bytes(frame[-6:]):
            return "bad signature"
        if ts > self.now() + FUTURE_WINDOW:   # would move our clock ahead for every stream
            return "future"
        key = (link_id, sysid, compid)
        last = self.streams.get(key)
        if last is not None:
            if ts <= last:
                return "replay"
            self.streams.move_to_end(key)
        else:
            if ts + NEW_STREAM_WINDOW < self.now():
                return "stale"
            if len(self.streams) >= self.max_streams:
                self.streams.popitem(last=False)
        self.streams[key] = ts
        self.updates += 1
        if ts > self.timestamp:
            self.timestamp = ts
        return None

    # --- saved with the vehicle's state (sitl/signing_state.py) ---------------------------
    def key_id(self) -> str:
        """Names the key without revealing it: saved stamps apply to this key only."""
        return hashlib.sha256(b"sitl-signing-state" + self.key).hexdigest()[:16]

    def state(self) -> dict:
        """Our clock and every stream's last timestamp, as JSON-ready data."""
        return {"key_id": self.key_id(), "timestamp": max(self.timestamp, self.sent_ts),
                "streams": [[k[0], k[1], k[2], ts] for k, ts in self.streams.items()]}

    def restore(self, doc: Any) -> bool:
        """Take the saved state back (a frame accepted before a restart stays refused).
        False (nothing changed) if it is for another key or malformed."""
        if not isinstance(doc, dict) or doc.get("key_id") != self.key_id():
            return False
        ts, rows = doc.get("timestamp"), doc.get("streams")
        if not isinstance(ts, int) or isinstance(ts, bool) or ts < 0 or not isinstance(rows, list):
            return False
        streams: OrderedDict[tuple[int, int, int], int] = OrderedDict()
        for r in rows[-self.max_streams:]:
            if (isinstance(r, list) and len(r) == 4
                    and all(isinstance(x, int) and not isinstance(x, bool) for x in r)
                    and all(0 <= x <= 255 for x in r[:3]) and 0 <= r[3] < 1 << 48):
                streams[(r[0], r[1], r[2])] = r[3]
        self.streams = streams
        self.timestamp = max(self.timestamp, ts, *streams.values())
        return True

    def needs_signature(self, msg: Any) -> bool:
        """Whether a decoded pymavlink message must be signed to be acted on."""
        mid = msg.get_msgId()
        if mid not in PROTECTED:
            return False
        if mid in _COMMAND_IDS and getattr(msg, "command", None) in READ_ONLY_COMMANDS:
            return False
        return True

    def accept(self, msg: Any) -> bool:
        """Decide on one received message: True to handle it, False to drop it (counted).
        Messages that need no signature are accepted unchecked (`authentic` tells whether
        one was validly signed)."""
        if not self.needs_signature(msg):
            return True
        reason = self._reason(msg)
        if reason is None:
            self.accepted_signed += 1
            return True
        self.refused[reason] += 1
        return False

    def authentic(self, msg: Any) -> bool:
        """True if ``msg`` carries a valid, fresh signature (updates the stream table)."""
        return self._reason(msg) is None

    def _reason(self, msg: Any) -> str | None:
        """`verify` of the message's frame, once per message (a second verify of the same
        frame would see its own timestamp and call it a replay)."""
        try:
            return msg._sitl_signing
        except AttributeError:
            r = msg._sitl_signing = self.verify(bytes(msg.get_msgbuf()))
            return r

    @property
    def refused_total(self) -> int:
        return sum(self.refused.values())

    def report(self, now_s: float) -> str | None:
        """A STATUSTEXT line about refusals since the last report, at most once per
        REPORT_PERIOD of ``now_s`` [s]; None when there is nothing new or it is too soon."""
        total = self.refused_total
        if total == self._reported_total:
            return None
        if self._last_report_s is not None and now_s - self._last_report_s < REPORT_PERIOD:
            return None
        self._last_report_s = now_s
        new = total - self._reported_total
        self._reported_total = total
        return f"Signing: refused {new} msgs ({total} since start)"[:50]
