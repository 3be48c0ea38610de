"""Named limits hold under floods (socket-free: a real Vehicle and MavlinkNode, bytes in):
new source addresses, oversized and endless mission uploads, event storms, signed-stream
spam. Memory cannot grow with the number of strangers or the length of an upload."""
import random

from pymavlink.dialects.v20 import common as mav

from sitl.mavlink import mission_proto, node as node_mod
from sitl.mavlink.signing import SigningPolicy
from tests.mavlink_rig import Rig, of_type


def test_flood_of_new_source_addresses_keeps_peer_tables_bounded():
    rig = Rig(instance=1)
    rng = random.Random(3)
    frame = rig.frame(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
    for link in rig.node.links:
        for _ in range(3000):
            rig.feed(frame, ("127.0.0.1", rng.randint(1024, 65535)), link)
            if rng.random() < 0.2:
                rig.feed(rng.randbytes(rng.randint(1, 280)), ("127.0.0.1", rng.randint(1024, 65535)), link)
        rig.drain()
    for link in rig.node.links:
        assert len(link.peers) <= link.peers.max_peers + 1  # + the fixed default peer


def test_oversized_mission_refused_without_allocating():
    rig = Rig(instance=1)
    got = rig.send(mav.MAVLink_mission_count_message(rig.sysid, 1, mission_proto.MAX_ITEMS + 1, 0))
    acks = of_type(got, "MISSION_ACK")
    assert acks and acks[-1].type == mav.MAV_MISSION_NO_SPACE
    assert rig.node.mission.upload is None


def test_endless_upload_is_capped_and_abandoned_uploads_expire():
    rig = Rig(instance=1)
    n = mission_proto.MAX_ITEMS
    rig.send(mav.MAVLink_mission_count_message(rig.sysid, 1, n, 0))
    for seq in range(n + 50):  # items past the announced count are never stored
        rig.send(mav.MAVLink_mission_item_int_message(
            rig.sysid, 1, seq, 6, 16, 0, 1, 0, 1.0, 0, 0, 473977420 + seq, 85455940, 10.0, 0))
    assert len(rig.vehicle.commander.mission_items) == n
    assert rig.node.mission.upload is None
    # another client starts an upload and goes silent: it is cancelled, not kept forever
    rig.send(mav.MAVLink_mission_count_message(rig.sysid, 1, 10, 0), addr=("127.0.0.1", 40001))
    assert rig.node.mission.upload is not None
    up = rig.node.mission.upload
    for _ in range(mission_proto.MAX_RETRIES + 1):
        up.last_s -= mission_proto.REQUEST_RETRY_S + 0.01  # wall time passing
        rig.node.mission.poll()
    assert rig.node.mission.upload is None
    assert len(rig.vehicle.commander.mission_items) == n  # the stored mission is untouched


def test_event_storm_queues_are_bounded():
    rig = Rig(instance=1)
    for i in range(10 * node_mod.MAX_EVENTS_QUEUED):
        rig.vehicle.emit(6, f"event {i}")
    assert len(rig.node._events) <= node_mod.MAX_EVENTS_QUEUED
    assert len(rig.vehicle.events) <= rig.vehicle.events.maxlen
    rig.node.poll()  # sends what is queued, at most the bound
    assert len(rig.node._events) == 0


def test_signing_stream_table_bounded_under_spam():
    key = bytes(32)
    pol = SigningPolicy(key)
    rng = random.Random(5)
    for i in range(5000):  # forged signed frames from ever new streams: never stored
        m = mav.MAVLink(None, srcSystem=rng.randint(1, 255), srcComponent=rng.randint(1, 255))
        m.signing.secret_key = bytes([1] * 32)
        m.signing.sign_outgoing = True
        m.signing.link_id = rng.randint(0, 255)
        pol.verify(m.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(m))
    assert len(pol.streams) == 0
