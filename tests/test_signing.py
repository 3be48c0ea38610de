"""MAVLink 2 signing policy, with pymavlink's own signing as the client (bytes, no sockets)."""
import time

import pytest
from pymavlink.dialects.v20 import common as mav

from sitl.mavlink.signing import (MAX_STREAMS, SigningKeyError, SigningPolicy, load_key,
                                  timestamp_now)

KEY = bytes(range(32))
OTHER = bytes(range(1, 33))


def client(key=KEY, sysid=245, compid=190, ts=None, link_id=1):
    """A pymavlink MAVLink object set up the way mavutil's setup_signing does it."""
    m = mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    if key is not None:
        m.signing.secret_key = key
        m.signing.sign_outgoing = True
        m.signing.link_id = link_id
        m.signing.timestamp = timestamp_now() if ts is None else ts
    return m


def parse(frame):
    """Decode like the vehicle does: a parser without the key (the policy verifies)."""
    p = mav.MAVLink(None)
    msgs = p.parse_buffer(frame)
    assert msgs and len(msgs) == 1
    return msgs[0]


def arm_cmd(c):
    return c.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(c)


def test_load_key_raw_hex_and_errors(tmp_path):
    raw = tmp_path / "raw.key"
    raw.write_bytes(KEY)
    assert load_key(raw) == KEY
    hexf = tmp_path / "hex.key"
    hexf.write_text(KEY.hex()[:32] + "\n" + KEY.hex()[32:] + "\n")
    assert load_key(hexf) == KEY
    for bad in (b"short", b"z" * 64, KEY + b"\n" * 3):
        f = tmp_path / "bad.key"
        f.write_bytes(bad)
        with pytest.raises(SigningKeyError, match="32 raw bytes or 64 hex"):
            load_key(f)
    with pytest.raises(SigningKeyError, match="cannot read"):
        load_key(tmp_path / "missing.key")


def test_signed_command_accepted_unsigned_and_replayed_refused():
    pol = SigningPolicy(KEY)
    c = client()
    frame = arm_cmd(c)
    assert pol.accept(parse(frame))
    assert not pol.accept(parse(frame))  # the same bytes again: replay
    assert pol.refused["replay"] == 1
    assert pol.accept(parse(arm_cmd(c)))  # the next one from the same stream
    assert not pol.accept(parse(arm_cmd(client(key=None))))
    assert not pol.accept(parse(arm_cmd(client(key=OTHER))))
    assert pol.refused == {"unsigned": 1, "bad signature": 1, "replay": 1, "stale": 0,
                           "future": 0}
    assert pol.accepted_signed == 2


def test_every_write_kind_is_protected():
    pol = SigningPolicy(KEY)
    u = client(key=None)
    writes = [
        u.param_set_encode(1, 1, b"GF_ACTION", 3.0, 6),
        u.mission_count_encode(1, 1, 5, 0),
        u.mission_item_int_encode(1, 1, 0, 6, 16, 0, 1, 0, 0, 0, 0, 0, 0, 10.0, 0),
        u.mission_clear_all_encode(1, 1, 0),
        u.mission_set_current_encode(1, 1, 0),
        u.set_mode_encode(1, 1, 196608),
        u.set_position_target_local_ned_encode(0, 1, 1, 1, 2552, 0, 0, -5, 0, 0, 0, 0, 0, 0, 0, 0),
        u.set_position_target_global_int_encode(0, 1, 1, 6, 2552, 0, 0, 5, 0, 0, 0, 0, 0, 0, 0, 0),
        u.set_attitude_target_encode(0, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, 0.5),
        u.manual_control_encode(1, 0, 0, 500, 0, 0),
        u.command_int_encode(1, 1, 6, 192, 0, 0, -1, 1, 0, 0, 473977420, 85455940, 500.0),
    ]
    for m in writes:
        assert not pol.accept(parse(m.pack(u))), m.get_type()
    assert pol.refused["unsigned"] == len(writes)


def test_telemetry_requests_answered_unsigned():
    pol = SigningPolicy(KEY)
    u = client(key=None)
    reads = [
        u.heartbeat_encode(6, 8, 0, 0, 4),
        u.param_request_list_encode(1, 1),
        u.param_request_read_encode(1, 1, b"GF_ACTION", -1),
        u.mission_request_list_encode(1, 1, 0),
        u.mission_request_int_encode(1, 1, 0, 0),
        u.ping_encode(1, 2, 0, 0),
        u.timesync_encode(0, 5),
        u.command_long_encode(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0),  # REQUEST_MESSAGE
        u.command_long_encode(1, 1, 520, 0, 1, 0, 0, 0, 0, 0, 0),
    ]
    for m in reads:
        assert pol.accept(parse(m.pack(u))), m.get_type()
    assert pol.refused_total == 0
    assert not pol.authentic(parse(reads[0].pack(u)))
    s = client()
    assert pol.authentic(parse(s.heartbeat_encode(6, 8, 0, 0, 4).pack(s)))


def test_stale_new_stream_refused():
    pol = SigningPolicy(KEY)
    old = client(ts=timestamp_now() - 2 * 60 * 100_000)  # two minutes behind
    assert not pol.accept(parse(arm_cmd(old)))
    assert pol.refused["stale"] == 1
    recent = client(ts=timestamp_now() - 30 * 100_000, link_id=2)  # 30 s behind: fine
    assert pol.accept(parse(arm_cmd(recent)))


def test_forged_frame_cannot_block_the_real_stream():
    """pymavlink's own check records a stream's timestamp before checking the signature;
    here a forged far-future frame must not make the real client's frames look like replays."""
    pol = SigningPolicy(KEY)
    real = client()
    forger = client(key=OTHER, ts=timestamp_now() + 10**12)
    assert not pol.accept(parse(arm_cmd(forger)))
    assert pol.accept(parse(arm_cmd(real)))


def test_stream_table_bounded():
    pol = SigningPolicy(KEY)
    for i in range(3 * MAX_STREAMS):
        c = client(sysid=1 + i % 250, compid=1 + i // 250, link_id=i % 256)
        assert pol.accept(parse(arm_cmd(c)))
    assert len(pol.streams) == MAX_STREAMS


def test_our_frames_verify_in_a_signing_pymavlink_client():
    """Telemetry flows: a client with signing on and no unsigned callback accepts our frames."""
    pol = SigningPolicy(KEY)
    enc = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    pol.configure_encoder(enc)
    c = client()
    c.signing.sign_outgoing = False  # only receiving here
    for _ in range(3):
        frame = enc.heartbeat_encode(2, 12, 1, 0, 3).pack(enc)
        msgs = c.parse_buffer(frame)
        assert msgs and msgs[0].get_type() == "HEARTBEAT" and msgs[0].get_signed()
    assert c.signing.goodsig_count == 3 and c.signing.badsig_count == 0
    # without the key, our frames are refused by that client
    enc2 = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    SigningPolicy(OTHER).configure_encoder(enc2)
    with pytest.raises(mav.MAVError):
        c.parse_buffer(enc2.heartbeat_encode(2, 12, 1, 0, 3).pack(enc2))


def test_refresh_keeps_encoder_on_the_wall_clock():
    now = [time.time()]
    pol = SigningPolicy(KEY, clock=lambda: now[0])
    enc = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    pol.configure_encoder(enc)
    t0 = enc.signing.timestamp
    now[0] += 100.0
    pol.refresh(enc)
    assert enc.signing.timestamp == pytest.approx(t0 + 100 * 100_000, abs=10)


def test_refusal_report_at_most_once_per_second():
    pol = SigningPolicy(KEY)
    u = client(key=None)
    assert pol.report(0.0) is None
    for _ in range(5):
        pol.accept(parse(arm_cmd(u)))
    text = pol.report(10.0)
    assert text == "Signing: refused 5 msgs (5 since start)" and len(text) <= 50
    pol.accept(parse(arm_cmd(u)))
    assert pol.report(10.5) is None
    assert pol.report(11.0) == "Signing: refused 1 msgs (6 since start)"
    assert pol.report(20.0) is None
