"""Lockstep over the wire, against the real emulator (`sitl run --lockstep`):
with pymavlink (MAV_CMD_USER_1 grants, the client library's lockstep) and with Zenoh
(sitl/<sysid>/lockstep/grant -> reached). Instances 177 (MAVLink), 178 (Zenoh) and 93
(the barrier after a PARAM_SET)."""
import json
import queue
import time

import pytest
from pymavlink import mavutil

from sitl.client import VehicleClient
from sitl.lockstep import MAV_CMD_SIM_GRANT
from tests.emulator import api_port, emulator

INST_MAV, INST_Z, INST_ECHO = 177, 178, 93


def _grant_ack(m, until_ms: int, wall_s: float = 10.0, sysid: int | None = None):
    """The final COMMAND_ACK (ACCEPTED) of a grant, and every message before it. With
    ``sysid`` the grant is sent again after 1 s of wall time without it, as the command
    protocol retries: a long grant at --speed max bursts its telemetry and can overflow
    this socket, ACK and all (a grant already reached is answered at once)."""
    seen = []
    end = time.monotonic() + wall_s
    resend = time.monotonic() + 1.0
    while time.monotonic() < end:
        if sysid is not None and time.monotonic() > resend:
            resend = time.monotonic() + 1.0
            m.mav.command_long_send(sysid, 1, MAV_CMD_SIM_GRANT, 0, until_ms, 0, 0, 0, 0, 0, 0)
        msg = m.recv_match(blocking=True, timeout=0.2)
        if msg is None:
            continue
        seen.append(msg)
        if msg.get_type() == "COMMAND_ACK" and msg.command == MAV_CMD_SIM_GRANT \
                and msg.result == mavutil.mavlink.MAV_RESULT_ACCEPTED:
            return msg, seen
    raise AssertionError(f"no final ACK of the grant to {until_ms} ms")


def test_pymavlink_grants_hold_sim_time_exactly():
    m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{api_port(INST_MAV)}",
                                   source_system=245, source_component=190)
    sysid = 1 + INST_MAV
    with emulator(INST_MAV, "--lockstep", speed="max"):
        m.wait_heartbeat(timeout=30)
        # A grant of 1.5 s at --speed max sends its telemetry in ~30 ms: more than this
        # socket holds. Keep ATTITUDE (50 Hz, time_boot_ms) and the heartbeat, stop the
        # rest, so that every message up to the horizon arrives (answered at time 0).
        for name in ("ATTITUDE_QUATERNION", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED",
                     "SERVO_OUTPUT_RAW", "ACTUATOR_OUTPUT_STATUS", "HIGHRES_IMU",
                     "NAMED_VALUE_FLOAT", "VFR_HUD", "GIMBAL_DEVICE_ATTITUDE_STATUS"):
            m.mav.command_long_send(sysid, 1, mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                    getattr(mavutil.mavlink, f"MAVLINK_MSG_ID_{name}"), -1,
                                    0, 0, 0, 0, 0)
        # paused at 0: nothing advances without a grant, even at --speed max
        time.sleep(0.5)
        m.mav.command_long_send(sysid, 1, MAV_CMD_SIM_GRANT, 0, 0, 0, 0, 0, 0, 0, 0)
        ack, seen = _grant_ack(m, 0)
        assert ack.result_param2 == 0
        assert max(getattr(x, "time_boot_ms", 0) for x in seen) == 0
        for until in (1000, 1500, 3020):
            m.mav.command_long_send(sysid, 1, MAV_CMD_SIM_GRANT, 0, until, 0, 0, 0, 0, 0, 0)
            ack, seen = _grant_ack(m, until, sysid=sysid)
            assert ack.result_param2 == until      # on the physics grid: reached exactly
            times = [x.time_boot_ms for x in seen if hasattr(x, "time_boot_ms")]
            assert times and max(times) == until   # telemetry up to the horizon, none past
            assert [x.get_type() for x in seen].count("HEARTBEAT") >= 1 or until - 1000 < 1000
        time.sleep(0.3)                            # still paused in wall time
        m.mav.command_long_send(sysid, 1, MAV_CMD_SIM_GRANT, 0, 0, 0, 0, 0, 0, 0, 0)
        ack, _ = _grant_ack(m, 0)                  # a barrier answers with the present
        assert ack.result_param2 == 3020
        # a bad time is refused and changes nothing
        m.mav.command_long_send(sysid, 1, MAV_CMD_SIM_GRANT, 0, -5, 0, 0, 0, 0, 0, 0)
        bad = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
        assert bad.command == MAV_CMD_SIM_GRANT and bad.result == mavutil.mavlink.MAV_RESULT_DENIED
        # the client library: commands take effect at the sim time the client saw
        c = VehicleClient(0, sysid, conn=m)
        c.enable_lockstep(0.02)
        c.horizon_ms = c.t_ms = 3020
        c.arm()
        t_arm = c.t
        c.sleep(1.0)
        assert c.armed and c.t == pytest.approx(t_arm + 1.0, abs=0.021)
    m.close()


def test_a_barrier_is_answered_after_the_param_set_echo_before_it():
    """A PARAM_SET echo waits for the saved parameters (--state-dir): a barrier sent right
    behind the PARAM_SET must still be answered after the echo, else a client sees the echo
    one grant later, and a scenario's next step moves by a grant (issue 17: the replay
    flake, takeoff at 1.05 s instead of 1.00 s)."""
    m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{api_port(INST_ECHO)}",
                                   source_system=245, source_component=190)
    sysid = 1 + INST_ECHO
    with emulator(INST_ECHO, "--lockstep", speed="max"):
        m.wait_heartbeat(timeout=30)
        for k in range(5):
            value = 2.0 + k
            # back to back: both datagrams wait in the socket when the first is handled
            m.mav.param_set_send(sysid, 1, b"MIS_TAKEOFF_ALT", value,
                                 mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
            m.mav.command_long_send(sysid, 1, MAV_CMD_SIM_GRANT, 0, 0, 0, 0, 0, 0, 0, 0)
            ack, seen = _grant_ack(m, 0)
            echoes = [x for x in seen if x.get_type() == "PARAM_VALUE"
                      and x.param_id == "MIS_TAKEOFF_ALT"]
            assert echoes and echoes[-1].param_value == pytest.approx(value), \
                [x.get_type() for x in seen]
    m.close()


def test_not_in_lockstep_the_grant_is_denied():
    m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{api_port(INST_MAV)}",
                                   source_system=245, source_component=190)
    with emulator(INST_MAV, speed="10"):
        m.wait_heartbeat(timeout=30)
        m.mav.command_long_send(1 + INST_MAV, 1, MAV_CMD_SIM_GRANT, 0, 1e6, 0, 0, 0, 0, 0, 0)
        ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
        assert ack.command == MAV_CMD_SIM_GRANT and ack.result == mavutil.mavlink.MAV_RESULT_DENIED
    m.close()


def test_zenoh_grants_hold_sim_time_exactly():
    zenoh = pytest.importorskip("zenoh")
    from sitl.telemetry.zenoh_bridge import zenoh_port
    sysid = 1 + INST_Z
    with emulator(INST_Z, "--lockstep", speed="max", zenoh=True):
        cfg = zenoh.Config()
        cfg.insert_json5("mode", '"client"')
        cfg.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{zenoh_port(INST_Z)}"]))
        cfg.insert_json5("scouting/multicast/enabled", "false")
        reached: queue.Queue = queue.Queue()
        poses: list[float] = []
        end = time.monotonic() + 30
        s = None
        while s is None:
            try:
                s = zenoh.open(cfg)
            except Exception:
                if time.monotonic() > end:
                    raise
                time.sleep(0.2)
        try:
            s.declare_subscriber(f"sitl/{sysid}/lockstep/reached",
                                 lambda smp: reached.put(json.loads(smp.payload.to_string())))
            s.declare_subscriber(f"sitl/{sysid}/pose",
                                 lambda smp: poses.append(json.loads(smp.payload.to_string())["t"]))
            grant = s.declare_publisher(f"sitl/{sysid}/lockstep/grant")
            time.sleep(0.5)   # the subscriptions are known to the emulator's peer

            def ask(ms):
                while True:   # retry until the emulator's subscriber is up
                    grant.put(str(ms))
                    try:
                        return reached.get(timeout=2.0)["t_ms"]
                    except queue.Empty:
                        if time.monotonic() > end:
                            raise AssertionError("no lockstep/reached on Zenoh")
            assert ask(0) == 0
            assert ask(2000) == 2000
            time.sleep(0.3)
            assert ask(0) == 2000       # paused: the barrier reports the same instant
            assert poses and max(poses) == pytest.approx(2.0, abs=1e-9)
            assert ask(2500) == 2500
            time.sleep(0.3)
            assert max(poses) == pytest.approx(2.5, abs=1e-9)
            grant.put("not a number")   # refused, nothing changes
            assert ask(0) == 2500
        finally:
            s.close()
