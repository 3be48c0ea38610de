"""The shared MAVLink client (sitl/client) without an emulator: a fake vehicle on a
loopback socket feeds it, so its pump, its sim-time waits, its mode names, parameter
encoding and geodesy are checked on their own."""
import math
import os
import socket
import sys
import threading
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mav  # noqa: E402

from sitl.api import FORCE_ARM_MAGIC, Mode  # noqa: E402
from sitl.client import (LinkError, VehicleClient, WaitTimeout, api_port, decode_param,  # noqa: E402
                         encode_param, mode_name, vehicle_ports)
from sitl.model.frames import Home  # noqa: E402


class FakeVehicle:
    """sysid 7 sending to the client's port; answers COMMAND_LONG with an ACK."""

    def __init__(self, port: int, result: int = 0):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.dest = ("127.0.0.1", port)
        self.enc = mav.MAVLink(None, srcSystem=7, srcComponent=1)
        self.dec = mav.MAVLink(None)
        self.result, self.t_ms, self.got = result, 0, []

    def send(self, msg) -> None:
        self.sock.sendto(msg.pack(self.enc), self.dest)

    def beat(self, dt_ms: int = 100, custom_mode: int = Mode.HOLD.value, armed=True) -> None:
        self.t_ms += dt_ms
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (128 if armed else 0)
        self.send(mav.MAVLink_heartbeat_message(2, 12, base, custom_mode, 4, 3))
        self.send(mav.MAVLink_local_position_ned_message(self.t_ms, 1.0, 2.0, -3.0, 0, 0, 0))

    def serve(self, delay_s: float = 0.0) -> bool:
        """Read one datagram; True if it held a COMMAND_LONG (answered with an ACK) or a
        PARAM_REQUEST_READ, answered ``delay_s`` [s wall] later (a slow round trip)."""
        try:
            data = self.sock.recv(4096)
        except socket.timeout:
            return False
        answered = False
        if delay_s:
            time.sleep(delay_s)          # the fake vehicle's slowness, not a test's wait
        for m in self.dec.parse_buffer(data) or ():
            self.got.append(m)
            if m.get_type() == "COMMAND_LONG":
                self.send(mav.MAVLink_command_ack_message(m.command, self.result))
                answered = True
            elif m.get_type() == "PARAM_REQUEST_READ":
                self.send(mav.MAVLink_param_value_message(m.param_id.encode(), 0.5,
                                                          mav.MAV_PARAM_TYPE_REAL32, 1, 0))
                answered = True
        return answered

    def answer_one_command(self, beats_after: int = 20, wall_s: float = 10.0,
                           delay_s: float = 0.0) -> None:
        """Serve until a command is answered, then keep time running for ``beats_after``
        heartbeats. No heartbeat goes out before the answer: queued ones would count as sim
        time spent waiting for the ACK (the client reads them first)."""
        answered, n = False, 0
        for _ in range(int(wall_s / 0.05)):
            answered = self.serve(delay_s) or answered
            if answered:
                self.beat()
                n += 1
                if n >= beats_after:
                    return


@pytest.fixture
def pair():
    c = VehicleClient(0, 7)  # udpin on an ephemeral port
    v = FakeVehicle(c.sock.getsockname()[1])
    yield c, v
    c.close()
    v.sock.close()


def test_pump_keeps_state_and_sim_time_and_answers_with_a_gcs_heartbeat(pair):
    c, v = pair
    v.beat(1500)
    c.wait(lambda: c.heartbeats and "LOCAL_POSITION_NED" in c.last, None, wall_s=5.0)
    assert (c.t_ms, c.t, c.armed, c.mode, c.pos) == (1500, 1.5, True, "HOLD", (1.0, 2.0, -3.0))
    v.serve()
    assert any(m.get_type() == "HEARTBEAT" and m.type == mav.MAV_TYPE_GCS for m in v.got)


def test_waits_count_sim_time_not_wall_time(pair):
    c, v = pair
    v.beat()
    c.wait(lambda: c.heartbeats, None, wall_s=5.0)
    stop = threading.Event()

    def clock():  # 10x faster than real time: 2 s of sim pass in ~0.2 s wall
        while not stop.wait(0.01):
            v.beat(100)
    th = threading.Thread(target=clock, daemon=True)
    th.start()
    try:
        t0 = c.t
        with pytest.raises(WaitTimeout):
            c.wait(lambda: False, 2.0, "never", wall_s=20.0)
        assert 2.0 <= c.t - t0 < 2.5
    finally:
        stop.set()
        th.join()


def test_command_ack_result_and_refusal(pair):
    c, v = pair
    v.beat()
    c.wait(lambda: c.heartbeats, None, wall_s=5.0)
    th = threading.Thread(target=v.answer_one_command, daemon=True)
    th.start()
    assert c.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE_ARM_MAGIC, sim_s=2.0) == 0
    th.join()
    sent = next(m for m in v.got if m.get_type() == "COMMAND_LONG")
    assert (sent.command, sent.param2, sent.target_system) == (400, FORCE_ARM_MAGIC, 7)
    v.result = mav.MAV_RESULT_DENIED
    th = threading.Thread(target=v.answer_one_command, daemon=True)
    th.start()
    with pytest.raises(LinkError, match="refused: DENIED"):
        c.command(mav.MAV_CMD_NAV_LAND, sim_s=2.0)
    th.join()


def test_a_request_counts_sim_time_from_the_vehicles_present_not_from_a_backlog(pair):
    """A caller busy elsewhere (a browser test, a plot) leaves seconds of sim time queued
    in the socket; the reply's window must not be spent reading them (CI failure of
    test_web_browser: 'no PARAM_VALUE' at --speed 4 under load)."""
    c, v = pair
    v.beat()
    c.wait(lambda: c.heartbeats, None, wall_s=5.0)
    for _ in range(200):                 # 20 s of sim time the client has not read yet
        v.beat(100)
    # the reply comes 0.8 s wall later (longer than REPLY_MIN_WALL_S), nothing before it:
    # the client reads the whole backlog first, and its window must not be spent by then
    th = threading.Thread(target=v.answer_one_command, kwargs={"delay_s": 0.8}, daemon=True)
    th.start()
    assert c.get_param("SIM_MOT1_LAMBDA", retries=0, sim_s=2.0) == 0.5
    th.join()
    assert c.t >= 20.0
    for _ in range(200):
        v.beat(100)
    th = threading.Thread(target=v.answer_one_command, kwargs={"delay_s": 0.8}, daemon=True)
    th.start()
    assert c.command(mav.MAV_CMD_NAV_LAND, sim_s=2.0) == 0
    th.join()


def test_a_slow_upload_is_not_restarted_by_the_client(pair):
    """A vehicle that takes longer than ``resend_s`` between requests (a loaded machine at
    --speed 10: 0.1 s wall is 1 s of sim) is waited for: a second MISSION_COUNT would
    restart the transfer (as PX4), so it is sent only while the vehicle has asked nothing."""
    c, v = pair
    v.beat()
    c.wait(lambda: c.heartbeats, None, wall_s=5.0)
    items = [{"frame": 6, "command": 16, "x": i, "y": i, "z": 10.0} for i in range(3)]
    got = []

    def vehicle():
        def request(seq):
            if seq:                      # 3 s of sim time and 0.6 s wall pass first
                for _ in range(30):
                    v.beat(100)
                time.sleep(0.6)
            v.send(mav.MAVLink_mission_request_int_message(245, 190, seq, 0))
        end = time.monotonic() + 20
        while time.monotonic() < end:
            try:
                data = v.sock.recv(4096)
            except socket.timeout:
                continue
            for m in v.dec.parse_buffer(data) or ():
                got.append(m)
                if m.get_type() == "MISSION_COUNT":
                    request(0)
                elif m.get_type() == "MISSION_ITEM_INT":
                    if m.seq == len(items) - 1:
                        v.send(mav.MAVLink_mission_ack_message(245, 190, 0, 0))
                        return
                    request(m.seq + 1)
    th = threading.Thread(target=vehicle, daemon=True)
    th.start()
    c.upload_mission(items, sim_s=30.0, resend_s=1.0)
    th.join()
    kinds = [m.get_type() for m in got if m.get_type() != "HEARTBEAT"]
    assert kinds == ["MISSION_COUNT"] + ["MISSION_ITEM_INT"] * 3, kinds


def test_datagrams_carry_their_arrival_not_their_read_time():
    """The reply window's clock (sitl/client/datagrams.py): a datagram queued before a
    mark reads as before it, however late it is read."""
    from sitl.client.datagrams import recv_stamped, stamp_arrivals

    class Conn:
        clients, clients_last_alive = set(), {}
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        rx.bind(("127.0.0.1", 0))
        tx.bind(("127.0.0.1", 0))
        rx.settimeout(2.0)
        stamped = stamp_arrivals(rx)
        assert stamped or not sys.platform.startswith("linux")
        tx.sendto(b"before", rx.getsockname())
        time.sleep(0.05)                 # the datagram waits queued; then the mark
        mark = time.time()
        tx.sendto(b"after", rx.getsockname())
        (d1, a1), (d2, a2) = (recv_stamped(rx, Conn, stamped) for _ in range(2))
        assert (d1, d2) == (b"before", b"after")
        if stamped:
            assert a1 < mark <= a2 <= time.time()
        assert tx.getsockname() in Conn.clients      # where pymavlink's udpin sends to
    finally:
        rx.close()
        tx.close()


def test_mode_names_are_api_mode():
    for m in Mode:
        assert mode_name(m.value) == m.name
    assert mode_name(4 << 16) == "HOLD"  # AUTO without a sub mode (PX4)
    assert mode_name(99 << 16) == f"UNKNOWN({99 << 16})"


def test_param_encoding_round_trips():
    for v in (0, 7, -3, 2**31 - 1):
        assert decode_param(encode_param(v, mav.MAV_PARAM_TYPE_INT32), mav.MAV_PARAM_TYPE_INT32) == v
    assert decode_param(encode_param(0.25, mav.MAV_PARAM_TYPE_REAL32),
                        mav.MAV_PARAM_TYPE_REAL32) == 0.25


def test_waypoint_geodesy_is_the_vehicles_wgs84(pair):
    c, _ = pair
    with pytest.raises(LinkError):
        c.home_frame()
    c.home, c.home_ned = (47.397742, 8.545594, 488.0), (5.0, -3.0, 0.0)
    lat, lon = c.global_of(105.0, 197.0)
    want = Home(47.397742, 8.545594, 488.0).ned_to_lla(100.0, 200.0, 0.0)
    assert math.isclose(lat, want[0], abs_tol=1e-12) and math.isclose(lon, want[1], abs_tol=1e-12)
    n, e = c.local_of(lat, lon)
    assert math.isclose(n, 105.0, abs_tol=1e-6) and math.isclose(e, 197.0, abs_tol=1e-6)


def test_port_plan():
    assert api_port(3) == 14543 and vehicle_ports(3) == (14583, 18573)
