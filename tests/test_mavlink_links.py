"""Link table from the config (PX4-SITL defaults, extra links, errors) and MAVLink 2
signing wired into the node. No sockets."""
import hashlib

import pytest
from pymavlink.dialects.v20 import common as mav

from sitl.config import ConfigError, load_config
from sitl.mavlink.links import link_specs
from tests.mavlink_rig import Rig, acks, of_type


def test_default_links_are_px4_sitl():
    for i in (0, 3):
        specs = {s.name: s for s in link_specs(load_config(), i)}
        assert (specs["gcs"].local_port, specs["gcs"].remote) == (18570 + i, ("127.0.0.1", 14550))
        assert (specs["api"].local_port, specs["api"].remote) == (14580 + i, ("127.0.0.1", 14540 + i))
        assert specs["gcs"].bind_host == "127.0.0.1"


def test_extra_links_and_rate_overrides():
    cfg = load_config(overrides={"mavlink": {"api": False, "links": [
        {"mode": "out", "host": "127.0.0.1", "port": 15000, "rates": {"ATTITUDE": 5}},
        {"mode": "listen", "port": 15001},
        {"name": "gcs", "rates": {"GLOBAL_POSITION_INT": 2}}]}})
    specs = link_specs(cfg, 1)
    assert [s.name for s in specs] == ["gcs", "link0", "link1"]
    gcs, out, listen = specs
    assert gcs.rates == {"GLOBAL_POSITION_INT": 2.0}
    assert out.remote == ("127.0.0.1", 15000) and out.local_port == 0 and out.rates == {"ATTITUDE": 5.0}
    assert listen.remote is None and listen.local_port == 15001


@pytest.mark.parametrize("links,key", [
    ([{"mode": "sideways", "port": 1}], "mavlink.links[0].mode"),
    ([{"mode": "out", "port": 70000}], "mavlink.links[0].port"),
    ([{"mode": "out", "port": 15000, "host": "10.0.0.1"}], "mavlink.links[0].host"),
    ([{"mode": "listen", "port": 15000, "rates": {"NOPE": 1}}], "mavlink.links[0].rates.NOPE"),
    ([{"mode": "listen", "port": 15000, "rates": {"ATTITUDE": -1}}], "mavlink.links[0].rates.ATTITUDE"),
    ([{"mode": "listen", "port": 15000, "colour": 1}], "mavlink.links[0].colour"),
    (["udp:1"], "mavlink.links[0]"),
])
def test_bad_link_config_names_the_key(links, key):
    cfg = load_config(overrides={"mavlink": {"links": links}})
    with pytest.raises(ConfigError) as e:
        link_specs(cfg, 0)
    assert e.value.key == key and e.value.file.endswith("default.yaml")


def test_only_loopback_by_default():
    cfg = load_config(overrides={"mavlink": {"host": "192.168.1.2"}})
    with pytest.raises(ConfigError) as e:
        link_specs(cfg, 0)
    assert e.value.key == "mavlink.host"


def test_per_link_rate_from_config_is_used():
    rig = Rig(instance=1, overrides={"mavlink": {"links": [{"name": "api",
                                                            "rates": {"ATTITUDE": 10}}]}})
    rig.node.poll()
    rig.drain()
    rig.run(2.0)
    assert abs(len(of_type(rig.replies(), "ATTITUDE")) - 20) <= 1
    assert abs(len(of_type(rig.all_sent("gcs"), "ATTITUDE")) - 100) <= 1


def _sign(frame: bytes, key: bytes, ts: int, link_id: int = 0) -> bytes:
    """MAVLink 2 signature on an unsigned v2 frame (sets the signed flag, fixes the CRC)."""
    b = bytearray(frame)
    b[2] |= 0x01
    # recompute CRC over header+payload with the new flag and the message's crc_extra
    from pymavlink.dialects.v20.common import mavlink_map, x25crc
    msgid = b[7] | (b[8] << 8) | (b[9] << 16)
    crc = x25crc(bytes(b[1:-2]))
    crc.accumulate(bytes([mavlink_map[msgid].crc_extra]))
    b[-2:] = crc.crc.to_bytes(2, "little")
    b += bytes([link_id]) + ts.to_bytes(6, "little")
    b += hashlib.sha256(key + bytes(b)).digest()[:6]
    return bytes(b)


def test_signing_refuses_unsigned_state_changes_but_answers_reads():
    from sitl.config import load_config as lc
    from sitl.mavlink.node import MavlinkNode
    from sitl.mavlink.signing import timestamp_now
    from sitl.vehicle import Vehicle
    key = bytes(range(32))
    rig = Rig(instance=1)
    rig.node = MavlinkNode(Vehicle(lc(), instance=1), lc(), 1, signing_key=key)
    rig.vehicle = rig.node.vehicle
    for link in rig.node.links:
        rig.sent[link.name] = []
        link.sink = (lambda name: lambda d, a: rig.sent[name].append((d, a)))(link.name)
    rig.node.started = True
    rig.link = rig.node.links[-1]
    set_lam = mav.MAVLink_param_set_message(rig.sysid, 1, b"SIM_MOT1_LAMBDA", 0.5,
                                            mav.MAV_PARAM_TYPE_REAL32)
    rig.drain()
    rig.feed(rig.frame(set_lam))
    assert rig.vehicle.params["SIM_MOT1_LAMBDA"] == 1.0           # unsigned: refused
    r = rig.cmd(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED           # reads need no signature
    assert r[0]._msgbuf[2] & 0x01                                  # our frames are signed
    rig.feed(_sign(rig.frame(set_lam), key, timestamp_now()))
    assert rig.vehicle.params["SIM_MOT1_LAMBDA"] == 0.5           # signed: applied
    rig.feed(_sign(rig.frame(mav.MAVLink_param_set_message(
        rig.sysid, 1, b"SIM_MOT1_LAMBDA", 0.6, mav.MAV_PARAM_TYPE_REAL32)), b"\x01" * 32,
        timestamp_now() + 10))
    assert rig.vehicle.params["SIM_MOT1_LAMBDA"] == 0.5           # wrong key: refused
