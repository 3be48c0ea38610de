"""The camera component (100) and the autopilot's camera / gimbal / servo / land-start
commands, bytes in / out on the in-process rig: one ACK per command from the component
addressed, bad numbers refused without a change, photos as CAMERA_TRIGGER and
CAMERA_IMAGE_CAPTURED, DO_SET_SERVO / DO_SET_ACTUATOR on SERVO_OUTPUT_RAW."""
import math

import pytest
from pymavlink.dialects.v20 import common as mav

from tests.mavlink_rig import Rig, acks, of_type, texts

NAN = math.nan


@pytest.fixture
def rig():
    return Rig(instance=1)


def _cam(rig, command, *p):
    p = list(p) + [0.0] * (7 - len(p))
    return rig.send(mav.MAVLink_command_long_message(rig.sysid, 100, command, 0, *p))


def test_camera_answers_as_its_own_component(rig):
    r = _cam(rig, mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_CAMERA_INFORMATION)
    a = of_type(r, "COMMAND_ACK", compid=100)
    assert len(a) == 1 and a[0].result == mav.MAV_RESULT_ACCEPTED
    assert not of_type(r, "COMMAND_ACK")                  # nothing from the autopilot
    info = of_type(r, "CAMERA_INFORMATION", compid=100)[0]
    assert bytes(info.model_name).rstrip(b"\0") == b"simulated camera"
    r = _cam(rig, mav.MAV_CMD_REQUEST_CAMERA_INFORMATION, 1)       # the legacy request
    assert of_type(r, "CAMERA_INFORMATION", compid=100)
    r = _cam(rig, mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_ATTITUDE)
    assert of_type(r, "COMMAND_ACK", compid=100)[0].result == mav.MAV_RESULT_UNSUPPORTED
    r = _cam(rig, 31999)
    assert of_type(r, "COMMAND_ACK", compid=100)[0].result == mav.MAV_RESULT_UNSUPPORTED
    rig.run(1.1)
    assert of_type(rig.all_sent(), "HEARTBEAT", compid=100)


def test_capture_commands_photos_and_refusals(rig):
    r = _cam(rig, mav.MAV_CMD_IMAGE_START_CAPTURE, 0, -1, 0)            # negative interval
    assert of_type(r, "COMMAND_ACK", compid=100)[0].result == mav.MAV_RESULT_DENIED
    assert any("interval" in t for t in texts(r))
    r = _cam(rig, mav.MAV_CMD_IMAGE_START_CAPTURE, 0, 0.5, 3)           # 3 photos, 0.5 s
    assert of_type(r, "COMMAND_ACK", compid=100)[0].result == mav.MAV_RESULT_ACCEPTED
    rig.drain()
    rig.run(2.0)
    sent = rig.replies()
    caps = of_type(sent, "CAMERA_IMAGE_CAPTURED", compid=100)
    trig = of_type(sent, "CAMERA_TRIGGER")
    assert [c.image_index for c in caps] == [0, 1, 2] and [t.seq for t in trig] == [0, 1, 2]
    dts = [(b.time_boot_ms - a.time_boot_ms) for a, b in zip(caps, caps[1:])]
    assert dts == [500, 500]
    c = caps[0]
    assert c.lat == round(rig.cfg["home.home_lat"] * 1e7) and c.relative_alt == 0
    # the autopilot's camera-trigger commands: bad numbers refused, state unchanged
    for bad in ((mav.MAV_CMD_DO_SET_CAM_TRIGG_DIST, NAN), (mav.MAV_CMD_DO_SET_CAM_TRIGG_DIST, -5),
                (mav.MAV_CMD_DO_SET_CAM_TRIGG_INTERVAL, math.inf)):
        r = rig.cmd(*bad)
        assert acks(r)[0].result == mav.MAV_RESULT_DENIED
    assert rig.vehicle.payload.camera.dist == 0.0
    assert acks(rig.cmd(mav.MAV_CMD_DO_DIGICAM_CONTROL, 0, 0, 0, 0, 1))[0].result == 0
    rig.run(0.1)
    assert rig.vehicle.payload.camera.count == 4


def test_gimbal_commands_and_status(rig):
    r = rig.cmd(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_GIMBAL_MANAGER_INFORMATION)
    gmi = of_type(r, "GIMBAL_MANAGER_INFORMATION")[0]
    assert gmi.gimbal_device_id == 1 and gmi.cap_flags & mav.GIMBAL_MANAGER_CAP_FLAGS_HAS_PITCH_AXIS
    r = rig.cmd(mav.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE, 245, 190, -1, -1, 0, 0, 0)
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED
    r = rig.cmd(mav.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, -30, 20, NAN, NAN, 0, 0, 0)
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED
    r = rig.cmd(mav.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, math.inf, 0, NAN, NAN, 0, 0, 0)
    assert acks(r)[0].result == mav.MAV_RESULT_DENIED
    rig.run(1.0)
    g = rig.vehicle.payload.gimbal
    assert abs(math.degrees(g.pitch) + 30) < 1e-6 and abs(math.degrees(g.yaw_rel) - 20) < 1e-6
    st = of_type(rig.replies(), "GIMBAL_MANAGER_STATUS")[-1]
    assert (st.primary_control_sysid, st.primary_control_compid) == (245, 190)
    att = of_type(rig.replies(), "GIMBAL_DEVICE_ATTITUDE_STATUS")[-1]
    w, x, y, z = att.q
    assert abs(math.degrees(math.asin(2 * (w * y - z * x))) + 30) < 0.1


def test_servo_and_actuator_on_output_channels(rig):
    assert acks(rig.cmd(mav.MAV_CMD_DO_SET_SERVO, 1, 1800))[0].result == 0
    assert acks(rig.cmd(mav.MAV_CMD_DO_SET_SERVO, 9, 1800))[0].result == mav.MAV_RESULT_DENIED
    assert acks(rig.cmd(mav.MAV_CMD_DO_SET_ACTUATOR, 0.5, NAN, -1, NAN, NAN, NAN, 0))[0].result == 0
    assert acks(rig.cmd(mav.MAV_CMD_DO_SET_ACTUATOR, 2, NAN, NAN, NAN, NAN, NAN, 0))[0].result \
        == mav.MAV_RESULT_DENIED
    rig.drain()
    rig.run(0.1)
    s = of_type(rig.replies(), "SERVO_OUTPUT_RAW")[-1]
    assert s.servo6_raw == 1800 and s.servo11_raw == 1750 and s.servo13_raw == 1000
    assert s.servo12_raw == 0 and s.servo5_raw == 0


def test_land_start_without_a_mission_refused(rig):
    r = rig.cmd(mav.MAV_CMD_DO_LAND_START, 0, 0, 0, 0, 0, 0, 0)
    assert acks(r)[0].result == mav.MAV_RESULT_FAILED
    assert any("DO_LAND_START" in t for t in texts(r))
