"""Codec and transport pieces of the MAVLink node: bytes in, bytes out, no sockets (but in
the check of who listens at a fixed remote, which binds one)."""
import math
import random

import pytest
from pymavlink.dialects.v20 import common as mav

from sitl.mavlink.codec import Decoder, Encoder, float_to_int_bytewise, int_to_float_bytewise
from sitl.mavlink import transport
from sitl.mavlink.transport import LinkSpec, Link, PeerTable, is_loopback


def _hb():
    return mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)


def test_bytewise_roundtrip_matches_px4_encoding():
    # MAVSDK sent SYS_FAILURE_EN = 1 as 1.4e-45 (int bits in a float)
    assert math.isclose(int_to_float_bytewise(1), 1.401298464324817e-45)
    for v in (0, 1, -1, 4001, 2**31 - 1, -2**31):
        assert float_to_int_bytewise(int_to_float_bytewise(v)) == v


def test_encoder_mavlink2_sequence_and_ids():
    enc = Encoder(sysid=3, compid=1)
    a = enc.encode(_hb())
    b = enc.encode(_hb())
    assert a[0] == 0xFD and b[0] == 0xFD          # MAVLink 2
    assert a[4] == 0 and b[4] == 1                 # sequence advances once per encode
    m = Decoder().parse(a)[0]
    assert (m.get_srcSystem(), m.get_srcComponent(), m.get_type()) == (3, 1, "HEARTBEAT")


def test_decoder_accepts_v1_and_v2():
    tx = mav.MAVLink(None, 255, 190)
    v1 = _hb().pack(tx, force_mavlink1=True)
    v2 = _hb().pack(tx)
    assert v1[0] == 0xFE and v2[0] == 0xFD
    d = Decoder()
    assert [m.get_type() for m in d.parse(v1)] == ["HEARTBEAT"]
    assert [m.get_type() for m in d.parse(v2 + v1)] == ["HEARTBEAT", "HEARTBEAT"]


def test_decoder_drops_bad_crc_truncation_garbage_and_unknown_ids():
    tx = mav.MAVLink(None, 255, 190)
    good = bytearray(_hb().pack(tx))
    d = Decoder()
    bad_crc = bytearray(good)
    bad_crc[-1] ^= 0xFF
    assert d.parse(bytes(bad_crc)) == []
    assert d.parse(bytes(good[:-3])) == []        # truncated: nothing, and no state leak
    assert [m.get_type() for m in d.parse(bytes(good))] == ["HEARTBEAT"]
    # unknown message id 0xABCDEF with a v2 header
    unknown = bytes([0xFD, 1, 0, 0, 0, 255, 190, 0xEF, 0xCD, 0xAB, 0, 0, 0])
    assert d.parse(unknown) == []
    rng = random.Random(1)
    for _ in range(2000):
        n = rng.randrange(0, 300)
        blob = bytes(rng.randrange(256) for _ in range(n))
        d.parse(blob)                             # never raises
    assert [m.get_type() for m in d.parse(bytes(good))] == ["HEARTBEAT"]
    assert d.bad > 0


def test_peer_table_bounded_and_forgets_silent_peers():
    t = PeerTable(max_peers=3, timeout_s=5.0, fixed=("127.0.0.1", 14550))
    assert t.addresses() == [("127.0.0.1", 14550)]
    assert t.heard(("127.0.0.1", 1), now=0.0) is True
    assert t.heard(("127.0.0.1", 1), now=1.0) is False
    t.heard(("127.0.0.1", 2), now=2.0)
    t.heard(("127.0.0.1", 3), now=3.0)
    assert t.heard(("127.0.0.1", 4), now=4.0) is False  # full of peers heard < 5 s ago
    assert ("127.0.0.1", 4) not in t.addresses() and t.refused == 1
    t.heard(("127.0.0.1", 4), now=6.5)           # evicts the one silent longest (1, 5.5 s)
    assert ("127.0.0.1", 1) not in t.addresses()
    assert len(t.addresses()) == 4               # 3 learned + the fixed remote
    t.expire(now=8.5)                            # 2 and 3 silent > 5 s
    assert sorted(t.addresses()) == [("127.0.0.1", 4), ("127.0.0.1", 14550)]
    t.expire(now=100.0)
    assert t.addresses() == [("127.0.0.1", 14550)]  # the fixed remote is never forgotten


def test_fixed_remote_gets_telemetry_only_while_a_socket_listens():
    """Nothing bound to the fixed remote's port: it is no destination (the datagrams
    would be dropped, each after a syscall and an ICMP error); once a socket binds it, it
    is one again at the next check. Heard peers and remote hosts are never checked."""
    import socket
    if transport.bound_udp_ports(now=1e9) is None:
        pytest.skip("this system does not list its UDP sockets (/proc/net/udp)")
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()                                  # a port nobody listens on now
    t = PeerTable(max_peers=3, timeout_s=5.0, fixed=("127.0.0.1", port))
    assert t.check_fixed(now=2e9) is False         # stopped listening: not a new listener
    assert t.addresses() == []
    t.heard(("127.0.0.1", port), now=0.0)          # a client sent from it: a peer
    assert t.addresses() == [("127.0.0.1", port)]
    t.expire(now=100.0)
    assert t.addresses() == []
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", port))
        t.check_fixed(now=2e9 + 0.1)               # the list is at most 0.25 s old
        assert t.addresses() == []
        assert t.check_fixed(now=2e9 + 1.0) is True   # began to listen: greet it
        assert t.addresses() == [("127.0.0.1", port)]
        assert t.check_fixed(now=2e9 + 2.0) is False  # once
    far = PeerTable(max_peers=3, timeout_s=5.0, fixed=("192.0.2.1", port))
    far.check_fixed(now=3e9)
    assert far.addresses() == [("192.0.2.1", port)]


def test_link_answers_source_and_refuses_non_loopback():
    got = []
    sent = []
    link = Link(LinkSpec("x", "127.0.0.1", 0), 4, 10.0,
                lambda l, d, a: got.append((d, a, l.heard(a))))
    link.sink = lambda d, a: sent.append((d, a))
    link._received(b"abc", ("10.1.2.3", 5000))
    assert got == [] and link.dropped == 1
    link._received(b"abc", ("127.0.0.1", 5000))
    link._received(b"abd", ("127.0.0.1", 5000))
    assert [g[2] for g in got] == [True, False]
    link.broadcast(b"hi")
    assert sent == [(b"hi", ("127.0.0.1", 5000))]
    assert is_loopback("127.0.0.5") and is_loopback("::1") and not is_loopback("localhost")


def test_boot_frames_go_to_fixed_remotes_and_the_node_continues_their_sequence():
    """`announce` sends SYS_STATUS (nothing present or healthy) then HEARTBEAT
    (MAV_STATE_UNINIT) from each link's socket to the link's fixed remote (the GCS and API
    ports), nothing where a link has no remote; the node's encoder seeded with its return
    value goes on at sequence number 2."""
    from sitl.config import load_config
    from sitl.mavlink import boot
    from sitl.mavlink.links import link_specs

    class Sock:   # records instead of sending: no port of a real GCS is touched
        def __init__(self):
            self.sent = []

        def sendto(self, data, addr):
            self.sent.append((data, addr))

    inst = 61
    cfg = load_config(None, {"mavlink": {"links": [{"name": "extra", "mode": "listen",
                                                      "port": 14999}]}})
    specs = link_specs(cfg, inst)
    socks = [Sock() for _ in specs]
    seq = boot.announce(socks, cfg, inst)
    assert [s.remote is None for s in specs] == [False, False, True]
    for sock, spec in zip(socks, specs):
        assert [addr for _, addr in sock.sent] == ([spec.remote] * 2 if spec.remote else [])
        if not sock.sent:
            continue
        st, hb = (Decoder().parse(data)[0] for data, _ in sock.sent)
        assert (st.get_type(), st.get_seq(), st.onboard_control_sensors_health) == \
            ("SYS_STATUS", 0, 0)
        assert (hb.get_srcSystem(), hb.get_seq(), hb.system_status) == (1 + inst, 1, 0)
        assert (hb.type, hb.autopilot, hb.base_mode, hb.custom_mode) == (2, 12, 1, (4 << 16) | (3 << 24))  # AUTO.LOITER
    nxt = Encoder(1 + inst, 1, seq).encode(_hb())
    assert Decoder().parse(nxt)[0].get_seq() == 2
