"""The encoder's own MAVLink 2 framing gives the same bytes as pymavlink's ``pack`` for
every message of the common dialect (random fields, trailing zeros, all-zero payloads), and
signed frames still go through pymavlink."""
import random

from pymavlink.dialects.v20 import common as mav

from sitl.mavlink.codec import Decoder, Encoder

_INT = {"int8_t": (-128, 127), "uint8_t": (0, 255), "int16_t": (-2**15, 2**15 - 1),
        "uint16_t": (0, 2**16 - 1), "int32_t": (-2**31, 2**31 - 1), "uint32_t": (0, 2**32 - 1),
        "int64_t": (-2**63, 2**63 - 1), "uint64_t": (0, 2**64 - 1)}


def _value(rng, ftype, n, zero):
    if ftype == "char":
        return b"" if zero else bytes(rng.randrange(32, 127) for _ in range(rng.randrange(n + 1)))
    def one():
        if zero or rng.random() < 0.3:
            return 0
        if ftype in ("float", "double"):
            return rng.uniform(-1e4, 1e4)
        lo, hi = _INT[ftype]
        return rng.randint(lo, hi)
    return [one() for _ in range(n)] if n else one()


def _args(cls, rng, zero=False):
    lens = dict(zip(cls.ordered_fieldnames, cls.array_lengths))
    return [_value(rng, t, lens[f], zero) for f, t in zip(cls.fieldnames, cls.fieldtypes)]


def test_every_common_message_frames_like_pymavlink():
    rng = random.Random(1)
    enc = Encoder(sysid=42, compid=1)
    ref = mav.MAVLink(None, srcSystem=42, srcComponent=1)
    classes = sorted(mav.mavlink_map.values(), key=lambda c: c.id)
    assert len(classes) > 150
    for rep in range(4):
        for cls in classes:
            args = _args(cls, rng, zero=(rep == 0))
            ours = enc.encode(cls(*args))
            ref.seq = (enc.mav.seq - 1) & 0xFF
            theirs = bytes(cls(*args).pack(ref))
            assert ours == theirs, cls.msgname
            assert [m.get_type() for m in Decoder().parse(ours)] == [cls.msgname]
            ref.seq = enc.mav.seq
            assert enc.encode_args(cls, tuple(args)) == bytes(cls(*args).pack(ref)), cls.msgname


def test_message_object_is_left_as_it_was():
    msg = mav.MAVLink_attitude_message(5, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0)
    Encoder(1).encode(msg)
    assert "_pack" not in vars(msg)
    assert msg.pack(mav.MAVLink(None, 1, 1))[0] == 0xFD   # still packs normally


def test_signed_frames_still_signed():
    enc = Encoder(sysid=7)
    enc.mav.signing.secret_key = bytes(range(32))
    enc.mav.signing.sign_outgoing = True
    enc.mav.signing.link_id = 1
    enc.mav.signing.timestamp = 1
    f = enc.encode(mav.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3))
    assert f[2] & mav.MAVLINK_IFLAG_SIGNED and len(f) == 12 + 9 + 13
    f = enc.encode_args(mav.MAVLink_heartbeat_message, (2, 12, 0, 0, 4, 3))
    assert f[2] & mav.MAVLINK_IFLAG_SIGNED and len(f) == 12 + 9 + 13
