"""SIM_SPEED changes the speed factor while running: pacing follows it from that instant,
and the trajectory is bit-identical to a run at one speed (in-process App, no sockets);
over MAVLink, PARAM_SET SIM_SPEED changes the real emulator's sim/wall ratio (instance 179)."""
import time

import pytest
from pymavlink import mavutil

from sitl.app import App
from sitl.clock import MaxSpeedClock, RealTimeClock
from sitl.config import load_config
from tests.emulator import api_port, emulator

T_END_US = 8_000_000


def _fly(clock, log_dir, changes=()):
    app = App(load_config(), clock, seed=3, log_dir=log_dir, mavlink=False)
    v = app.slots[0].vehicle
    app.at(100_000, v.commander.arm)
    app.at(200_000, lambda: v.commander.takeoff(3.0))
    for t_us, speed in changes:
        app.at(t_us, lambda s=speed: v.params.set("SIM_SPEED", s))
    w0 = time.perf_counter()
    app.run_sync(until_us=T_END_US)
    wall = time.perf_counter() - w0
    return (app.run_dir / f"sysid{v.sysid}.csv").read_bytes(), wall, app, v


def test_speed_changes_keep_the_trajectory_and_follow_the_pacing(tmp_path):
    ref, _, _, v0 = _fly(MaxSpeedClock(), tmp_path / "max")
    assert v0.params["SIM_SPEED"] == 0.0          # --speed max shows as 0
    got, wall, app, v = _fly(RealTimeClock(4.0), tmp_path / "var",
                             changes=((2_000_000, 0.0), (5_000_000, 16.0)))
    assert got == ref                               # bit-identical truth
    # 2 s at 4x, 3 s as fast as possible, 3 s at 16x: at least 0.5 + 0.19 s of wall,
    # and far less than the 8 s of one real-time speed
    assert 0.68 <= wall < 6.0, wall
    assert app.clock.speed == 16.0 and v.params["SIM_SPEED"] == 16.0


def test_out_of_range_speed_is_refused():
    app = App(load_config(), MaxSpeedClock(), mavlink=False)
    v = app.slots[0].vehicle
    assert v.params.set("SIM_SPEED", -1.0) is not None
    assert app.clock.speed is None and v.params["SIM_SPEED"] == 0.0


def _ratio(m, sysid, wall_s):
    """sim/wall over ``wall_s`` from the vehicle's ATTITUDE time_boot_ms, read off the raw
    datagrams (cheap enough to keep up: pymavlink's parser falls behind on a busy machine)."""
    sock = m.port
    sock.settimeout(0.2)
    pts = []
    end = time.monotonic() + wall_s
    while time.monotonic() < end:
        try:
            data = sock.recv(65536)
        except OSError:
            continue
        # MAVLink 2: msgid in bytes 7-9, sysid byte 5, time_boot_ms first in the payload
        if data[:1] == b"\xfd" and data[7:10] == b"\x1e\x00\x00" and data[5] == sysid:
            pts.append((time.monotonic(), int.from_bytes(data[10:14], "little") / 1e3))
    # least squares after the first 0.5 s (frames queued before the measurement)
    pts = [p for p in pts if p[0] >= pts[0][0] + 0.5]
    n = len(pts)
    mw, ms = sum(w for w, _ in pts) / n, sum(x for _, x in pts) / n
    return sum((w - mw) * (x - ms) for w, x in pts) / sum((w - mw) ** 2 for w, _ in pts)


def test_param_set_sim_speed_over_mavlink():
    inst = 179
    sysid = 1 + inst
    m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{api_port(inst)}",
                                   source_system=245, source_component=190)
    with emulator(inst, speed="1"):
        m.wait_heartbeat(timeout=30)
        _ratio(m, sysid, 1.5)   # start-up: a loaded machine may still be catching up
        r1 = _ratio(m, sysid, 2.5)
        m.mav.param_set_send(sysid, 1, b"SIM_SPEED", 3.0, mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
        echo = m.recv_match(type="PARAM_VALUE", blocking=True, timeout=5)
        assert echo.param_id == "SIM_SPEED" and echo.param_value == 3.0
        r3 = _ratio(m, sysid, 2.5)
    m.close()
    # (a low speed: the shared test machine keeps it even when busy)
    assert r1 == pytest.approx(1.0, rel=0.05)
    assert r3 == pytest.approx(3.0, rel=0.1)
