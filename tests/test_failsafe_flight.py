"""Failsafes in the real emulator, driven by pymavlink: trigger each one and see the
action (mode in HEARTBEAT, armed state) and its STATUSTEXT. Instances 28-32."""
import json
import math
import threading
import time

import pytest

from sitl.model.frames import Home
from tests.emulator import emulator, output
from tests.rel_client import Client

pytestmark = pytest.mark.timeout(180)


@pytest.fixture
def fly(request):
    """Start the emulator of the given instance; yield a connected client."""
    def start(instance: int, *args: str, gcs_heartbeat: bool = True, speed: str = "10",
              zenoh: bool = False):
        cm = emulator(instance, "--state-dir", str(request.getfixturevalue("tmp_path")),
                      *args, speed=speed, zenoh=zenoh)
        proc = cm.__enter__()
        request.addfinalizer(lambda: cm.__exit__(None, None, None))
        c = Client(instance, gcs_heartbeat=gcs_heartbeat)
        request.addfinalizer(c.close)
        try:
            c.connect()
        except AssertionError:
            raise AssertionError(output(proc)) from None
        c.proc = proc
        return c
    return start


def test_datalink_loss_rtl_then_regained_reported_not_undone(fly):
    c = fly(28, speed="1")  # 5 s sim > the 3 s wall grace for real (wall-clock) GCSs
    c.set_param("NAV_DLL_ACT", 2)
    c.set_param("COM_DL_LOSS_T", 5)
    c.takeoff(5.0)
    t0 = c.t
    c.gcs_heartbeat = False  # the GCS goes silent
    t_fs = c.wait(lambda: c.text_seen("GCS connection lost", t0), 10.0, "data-link failsafe")
    assert 5.0 <= t_fs - c.last_hb_sent <= 5.5
    assert c.text_seen("failsafe Return", t0)
    c.wait(lambda: c.mode == "RTL", 2.0, "RTL")
    c.gcs_heartbeat = True
    t1 = c.t
    c.wait(lambda: c.text_seen("Data link regained", t1), 5.0, "regained")
    c.sleep(2.0)
    assert c.mode in ("RTL", "LAND")  # the action was not undone


def test_offboard_loss_lands(fly):
    c = fly(29, speed="2")  # 1.5 s sim > the 0.5 s wall grace; a busy machine cannot starve it
    c.set_param("COM_OBL_RC_ACT", 4)
    c.set_param("COM_OF_LOSS_T", 1.5)
    c.takeoff(4.0)
    n, e, d = c.pos

    def stream(sim_s):
        end = c.t + sim_s
        nxt = 0.0
        while c.t < end:
            if c.t >= nxt:
                nxt = c.t + 0.05
                c.conn.mav.set_position_target_local_ned_send(
                    0, c.sysid, 1, 1, 2552, n, e, -4.0, 0, 0, 0, 0, 0, 0, 0, 0)
            c.wait(lambda: True, 1.0)
    stream(1.0)
    c.set_mode("OFFBOARD")
    stream(2.0)
    assert c.mode == "OFFBOARD"
    t0 = c.t
    t_fs = c.wait(lambda: c.text_seen("Offboard signal lost", t0), 5.0, "offboard failsafe")
    assert 1.4 <= t_fs - t0 <= 2.5, c.texts
    c.wait(lambda: c.mode == "LAND", 2.0, "Land")
    assert c.text_seen("failsafe Land", t0)


def test_battery_low_returns_critical_lands(fly):
    c = fly(30)
    c.set_param("COM_LOW_BAT_ACT", 3)
    c.set_param("BAT1_CAPACITY", 40.0)  # [mAh] a few seconds of hover
    c.takeoff(3.0)
    bs = c.last["BATTERY_STATUS"]
    ss = c.last["SYS_STATUS"]
    assert bs.battery_remaining < 100 and bs.current_battery > 0
    # SYS_STATUS (2 Hz) and BATTERY_STATUS (1 Hz) are up to 1 s of sim time apart, and this
    # tiny battery drains several percent per second: allow that much, plus rounding.
    drain_pct_per_s = bs.current_battery / 100.0 * (1000.0 / 3600.0) / 40.0 * 100.0
    assert ss.voltage_battery > 10000 and ss.battery_remaining == pytest.approx(
        bs.battery_remaining, abs=1 + drain_pct_per_s)
    t0 = c.t
    c.wait(lambda: c.text_seen("Low battery", t0), 60.0, "low battery")
    # the mode change as its STATUSTEXT: this tiny battery can pass from Return to Land
    # between two 1 Hz HEARTBEATs when the client falls behind (a loaded machine)
    c.wait(lambda: c.mode == "RTL" or c.text_seen("Flight mode: Return", t0), 2.0,
           "RTL on low battery")
    assert c.text_seen("failsafe Return")
    c.wait(lambda: c.text_seen("Critical battery"), 60.0, "critical battery")
    stale = c.last["BATTERY_STATUS"]        # 1 Hz: may predate the critical level
    c.wait(lambda: c.mode == "LAND", 2.0, "Land on critical battery")
    c.wait(lambda: c.last["BATTERY_STATUS"] is not stale, 2.0, "a fresh BATTERY_STATUS")
    assert c.last["BATTERY_STATUS"].battery_remaining <= 7   # BAT_CRIT_THR 7 %, rounded


def test_geofence_horizontal_holds(fly):
    c = fly(31)
    c.set_param("GF_MAX_HOR_DIST", 15.0)
    c.set_param("GF_ACTION", 2)
    c.takeoff(5.0)
    home = c.last["HOME_POSITION"]
    frame = Home(home.latitude / 1e7, home.longitude / 1e7, home.altitude / 1000.0)
    lat, _, _ = frame.ned_to_lla(60.0, 0.0, 0.0)   # 60 m north of home
    t0 = c.t
    c.command(192, -1, 1, 0, float("nan"), frame_int=True, x=int(lat * 1e7),
              y=home.longitude, z=home.altitude / 1000.0 + 5.0)
    c.wait(lambda: c.text_seen("Geofence horizontal", t0), 40.0, "geofence")
    c.wait(lambda: c.mode == "HOLD", 2.0, "Hold")
    c.sleep(5.0)
    assert 15.0 < math.hypot(c.pos[0], c.pos[1]) < 25.0  # stopped near the fence


def test_geofence_vertical_lands(fly):
    c = fly(31)
    c.set_param("GF_MAX_VER_DIST", 6.0)
    c.set_param("GF_ACTION", 5)
    c.set_param("MIS_TAKEOFF_ALT", 10.0)
    c.command(400, 1)
    c.command(22, float("nan"), 0, 0, float("nan"), float("nan"), float("nan"), float("nan"))
    c.wait(lambda: c.text_seen("Geofence vertical"), 30.0, "vertical geofence")
    c.wait(lambda: c.mode == "LAND", 2.0, "Land")
    assert -c.pos[2] < 9.0


def zenoh_status(instance: int):
    """Subscribe to sitl/<sysid>/status of a running emulator; returns (session, list)."""
    import zenoh
    got: list[dict] = []
    lock = threading.Lock()
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", f'["tcp/127.0.0.1:{7447 + instance}"]')
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    for _ in range(50):
        try:
            session = zenoh.open(conf)
            break
        except Exception:
            time.sleep(0.1)

    def on_sample(smp):
        with lock:
            got.append(json.loads(smp.payload.to_string()))
    session.declare_subscriber(f"sitl/{1 + instance}/status", on_sample)
    return session, got


def test_crash_hard_touchdown_disarms_and_stays_down(fly):
    c = fly(32, zenoh=True)
    session, status = zenoh_status(32)
    try:
        c.takeoff(10.0)
        t0 = c.t
        for i in (1, 2, 3, 4):  # too little thrust to hover, enough to stay level
            c.set_param(f"SIM_MOT{i}_LAMBDA", 0.3)
        c.wait(lambda: c.text_seen("crash detected", t0), 20.0, "crash")
        assert c.text_seen("crash detected: touchdown", t0), c.texts[-5:]
        c.wait(lambda: not c.armed, 2.0, "disarmed")
        c.wait(lambda: c.landed == 1, 5.0, "on ground")
        c.wait(lambda: c.last["HEARTBEAT"].system_status == 6, 2.0, "MAV_STATE_EMERGENCY")
        c.wait(lambda: any(s.get("crashed") for s in list(status)), 5.0, "Zenoh status crashed")
        assert any("touchdown" in s["crash_reason"] for s in list(status) if s.get("crashed"))
        for i in (1, 2, 3, 4):
            c.set_param(f"SIM_MOT{i}_LAMBDA", 1.0)
        c.sleep(5.0)
        assert not c.armed and -c.pos[2] < 0.2  # stays down
        so = c.last["SERVO_OUTPUT_RAW"]
        assert max(so.servo1_raw, so.servo2_raw, so.servo3_raw, so.servo4_raw) < 1000  # stopped
        c.command(400, 1)  # may be re-armed
        c.wait(lambda: c.armed and c.last["HEARTBEAT"].system_status == 4, 2.0, "re-armed")
        c.wait(lambda: not status[-1]["crashed"], 5.0, "Zenoh status cleared")
    finally:
        session.close()


def test_flip_disarms(fly):
    c = fly(32)
    c.takeoff(15.0)
    t0 = c.t
    c.set_param("SIM_MOT1_LAMBDA", 0.0)  # two adjacent motors: it rolls over
    c.set_param("SIM_MOT2_LAMBDA", 0.0)
    c.wait(lambda: c.text_seen("crash detected: flip", t0), 5.0, "flip")
    c.wait(lambda: not c.armed, 1.0, "disarmed")
    c.wait(lambda: c.landed == 1, 10.0, "on the ground")
    c.sleep(3.0)
    assert not c.armed and -c.pos[2] < 0.2
    assert sum("crash detected" in s for t, _v, s in c.texts if t >= t0) == 1  # once


def test_wall_clock_gcs_is_not_lost_at_high_speed(fly):
    """QGC and MAVSDK send HEARTBEAT at 1 Hz of wall time (here every 1.5 s: a slow machine
    must still give > 5 s of sim between two): at --speed max that is more sim time than
    COM_DL_LOSS_T between heartbeats, yet the link is alive."""
    c = fly(28, speed="max", gcs_heartbeat=False)
    # the test reads only STATUSTEXT and sim time: at --speed max the 50 Hz streams would
    # outrun a client starved of CPU (CI's other worker) and its socket would drop the text
    c.link.set_rates(10.0, wanted=("ATTITUDE",), unwanted=(
        "ATTITUDE_QUATERNION", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "SERVO_OUTPUT_RAW",
        "ACTUATOR_OUTPUT_STATUS", "HIGHRES_IMU", "NAMED_VALUE_FLOAT", "VFR_HUD"))
    c.set_param("COM_DL_LOSS_T", 5)
    w_end = time.monotonic() + 7.0
    next_hb, sent_at = 0.0, []
    while time.monotonic() < w_end:
        if time.monotonic() >= next_hb:
            next_hb = time.monotonic() + 1.5
            c.conn.mav.heartbeat_send(6, 8, 0, 0, 4)
            sent_at.append(c.t)
        c.pump(max_wall_s=0.1)  # keep the 1.5 s wall cadence even if the socket never drains
        time.sleep(0.002)
    gaps = [b - a for a, b in zip(sent_at, sent_at[1:])]
    assert max(gaps) > 5.0, gaps  # the sim-time gap alone would have flagged a loss
    # judged from the first heartbeat of the 1.5 s cadence on: how long the connect step
    # before it took in wall time depends on the machine's load, not on the rule tested
    assert not c.text_seen("Connection to ground station lost", sent_at[0]), c.texts
    w0 = time.monotonic()
    c.wait(lambda: c.text_seen("Connection to ground station lost"), 600.0, "loss once silent")
    assert time.monotonic() - w0 < 6.0  # about 3 s wall after the last heartbeat
