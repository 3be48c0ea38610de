"""Thousands of bad datagrams over real UDP to a hovering emulator process (instance 5).

The vehicle is flown with pymavlink on its API link; the bad input arrives on an extra
``listen`` link from the config (also proving config links work). The process must not
log a traceback, every command addressed to it gets exactly one ACK, heartbeats keep
coming (no pause over 1.5 s of sim time) and the vehicle keeps hovering where it was.
The client also starts a while after the vehicle, whose sends meanwhile hit closed ports
(ICMP port unreachable), which must not disturb the link."""
import math
import socket
import time

import pytest
import yaml
from pymavlink.dialects.v20 import common as mav

from sitl.api import Mode
from tests.emulator import api_port, emulator, output
from tests.mavlink_client import Client
from tests.mavlink_fuzz import Fuzzer

INSTANCE = 5
SYSID = 1 + INSTANCE
LISTEN_PORT = 14690 + INSTANCE
N_DATAGRAMS = 4000
pytestmark = pytest.mark.timeout(180)

HANDLED = {"COMMAND_LONG", "COMMAND_INT", "HEARTBEAT", "PING", "TIMESYNC", "SET_MODE",
           "MANUAL_CONTROL", "SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT",
           "SET_ATTITUDE_TARGET", "PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET",
           "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_LIST",
           "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK", "MISSION_CLEAR_ALL",
           "MISSION_SET_CURRENT"}


def test_udp_fuzz_hovering_vehicle(tmp_path):
    cfg = tmp_path / "links.yaml"
    cfg.write_text(yaml.safe_dump({"mavlink": {"links": [{"mode": "listen",
                                                          "port": LISTEN_PORT}]}}))
    with emulator(INSTANCE, "--config", str(cfg), speed="2") as proc:
        time.sleep(1.5)   # the vehicle sends to ports nobody listens on yet
        c = Client(api_port(INSTANCE), SYSID)
        try:
            c.heartbeat()
            c.wait(lambda: "HEARTBEAT" in c.last, 10, wall_s=20, what="heartbeat")
            assert c.command(mav.MAV_CMD_NAV_TAKEOFF) == mav.MAV_RESULT_ACCEPTED
            assert c.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
            c.wait(lambda: c.custom_mode() == Mode.HOLD.value and c.rel_alt() > 2.3, 30,
                   what="hover")
            c.sleep_sim(2)
            p0 = c.last["LOCAL_POSITION_NED"]
            pos0 = (p0.x, p0.y, p0.z)
            c.keep_log = False
            hb_t: list[int] = []

            fz = Fuzzer(SYSID, HANDLED, seed=99)
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
            s.bind(("127.0.0.1", 0))
            s.setblocking(False)
            rx = mav.MAVLink(None)
            rx.robust_parsing = True
            n_acks = 0

            def drain():
                nonlocal n_acks
                while True:
                    try:
                        data, _ = s.recvfrom(65536)
                    except BlockingIOError:
                        return
                    if len(data) > 9 and data[0] == 0xFD and data[7] == 77 and data[8] == 0:
                        n_acks += sum(1 for m in rx.parse_buffer(data) or []
                                      if m.get_type() == "COMMAND_ACK")

            last_hb = None
            for k in range(N_DATAGRAMS):
                s.sendto(fz.datagram(k), ("127.0.0.1", LISTEN_PORT))
                if k % 20 == 19:
                    drain()
                    c.pump(timeout=0.0)
                    hb = c.last.get("HEARTBEAT")
                    if hb is not last_hb:
                        hb_t.append(c.t_ms)
                        last_hb = hb
                    time.sleep(0.03)   # ~650 datagrams/s for ~6 s
            t_wait = time.monotonic() + 2.0
            while time.monotonic() < t_wait and n_acks < fz.commands_to_us:
                drain()
                time.sleep(0.02)
            assert proc.poll() is None, output(proc)
            assert n_acks == fz.commands_to_us, (n_acks, fz.commands_to_us)
            gaps = [b - a for a, b in zip(hb_t, hb_t[1:])]
            assert hb_t and max(gaps) < 1500, gaps
            s.close()
            c.pump()
            p = c.last["LOCAL_POSITION_NED"]
            assert math.dist((p.x, p.y, p.z), pos0) < 1.0
            assert c.armed() and c.custom_mode() == Mode.HOLD.value
            # still fully responsive
            c.keep_log = True
            assert c.command(mav.MAV_CMD_NAV_LAND) == mav.MAV_RESULT_ACCEPTED
            assert "Traceback" not in output(proc), output(proc)
        finally:
            c.close()
