"""The camera and the gimbal on MAVLink, as PX4 SITL presents them (a MAVLink camera
on component 100, MAV_COMP_ID_CAMERA, with its own HEARTBEAT (MAV_TYPE_CAMERA); PX4's
gimbal manager on the autopilot, component 1, driving a non-MAVLink gimbal device, id 1).
Only encoding and the exchange: the camera and gimbal themselves are the vehicle's
payload (`sitl.api.PayloadView`, sitl/payload).

- Camera component (100): HEARTBEAT with the autopilot's; answers MAV_CMD_REQUEST_MESSAGE (and the legacy
  REQUEST_CAMERA_*) with CAMERA_INFORMATION, CAMERA_SETTINGS, STORAGE_INFORMATION,
  CAMERA_CAPTURE_STATUS; takes IMAGE_START/STOP_CAPTURE, VIDEO_START/STOP_CAPTURE,
  SET_CAMERA_MODE/ZOOM/FOCUS; sends CAMERA_IMAGE_CAPTURED for every photo.
- Autopilot (1): CAMERA_TRIGGER for every photo; the camera-trigger, gimbal, ROI, servo
  and land-start commands (`COMMANDS`, merged into the command table); the streams
  GIMBAL_DEVICE_ATTITUDE_STATUS, GIMBAL_MANAGER_STATUS, GIMBAL_MANAGER_INFORMATION.
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mav

from sitl.api import Severity
from sitl.mavlink.codec import Encoder
from sitl.mavlink.commands import ACCEPTED, DENIED, FAILED, TEMP_REJECTED, UNSUPPORTED, Cmd, Denied

COMPID = mav.MAV_COMP_ID_CAMERA          # 100
GIMBAL_DEVICE_ID = 1                     # 1..6: a non-MAVLink gimbal behind the autopilot
_CAM_CAPS = (mav.CAMERA_CAP_FLAGS_CAPTURE_VIDEO | mav.CAMERA_CAP_FLAGS_CAPTURE_IMAGE |
             mav.CAMERA_CAP_FLAGS_HAS_MODES | mav.CAMERA_CAP_FLAGS_HAS_BASIC_ZOOM |
             mav.CAMERA_CAP_FLAGS_HAS_BASIC_FOCUS)
_GMB_CAPS = (mav.GIMBAL_MANAGER_CAP_FLAGS_HAS_PITCH_AXIS | mav.GIMBAL_MANAGER_CAP_FLAGS_HAS_PITCH_LOCK
             | mav.GIMBAL_MANAGER_CAP_FLAGS_HAS_YAW_AXIS | mav.GIMBAL_MANAGER_CAP_FLAGS_HAS_YAW_FOLLOW
             | mav.GIMBAL_MANAGER_CAP_FLAGS_HAS_YAW_LOCK | mav.GIMBAL_MANAGER_CAP_FLAGS_HAS_ROLL_LOCK
             | mav.GIMBAL_MANAGER_CAP_FLAGS_SUPPORTS_YAW_IN_EARTH_FRAME
             | mav.GIMBAL_MANAGER_CAP_FLAGS_CAN_POINT_LOCATION_GLOBAL)
STORAGE_MIB = 32768.0


def _name(s: str, n: int = 32) -> list[int]:
    b = s.encode()[:n]
    return list(b) + [0] * (n - len(b))


def _ms(node) -> int:
    return (node.vehicle.t_us // 1000) & 0xFFFFFFFF


class CameraLink:
    """The camera component's own sender (source compid 100) on the node's links."""

    def __init__(self, node) -> None:
        self.node = node
        self.enc = Encoder(node.sysid, COMPID)
        if node.signing is not None:
            node.signing.configure_encoder(self.enc.mav)
        self.control = (0, 0)     # gimbal manager primary control (sysid, compid)

    def encode(self, msg) -> bytes:
        data = self.enc.encode(msg)
        if self.node._taps:
            self.node._tap(data)
        return data

    def broadcast(self, msg) -> None:
        data = self.encode(msg)
        for link in self.node.links:
            link.broadcast(data)

    def reply(self, ctx, msg) -> None:
        ctx.link.send_to(self.encode(msg), ctx.addr)

    def heartbeat(self) -> bytes:
        """The camera's HEARTBEAT frame, sent with the autopilot's (just before it, on the
        same links: pymavlink's mavutil keeps only the newest HEARTBEAT of a system, and its
        set_mode() reads the autopilot type there)."""
        return self.encode(mav.MAVLink_heartbeat_message(
            mav.MAV_TYPE_CAMERA, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE, 3))


# --- messages --------------------------------------------------------------------------

def camera_information(node):
    return mav.MAVLink_camera_information_message(
        _ms(node), _name("sitl"), _name("simulated camera"), 0, 4.5, 6.17, 4.55, 4000, 3000,
        0, _CAM_CAPS, 0, b"", GIMBAL_DEVICE_ID, 0)


def camera_settings(node):
    s = node.vehicle.payload.camera.status(node.vehicle.t_us)
    return mav.MAVLink_camera_settings_message(_ms(node), s.mode, s.zoom, s.focus, 0)


def storage_information(node):
    used = node.vehicle.payload.camera.status(node.vehicle.t_us).image_count * 4.0  # [MiB]
    return mav.MAVLink_storage_information_message(
        _ms(node), 1, 1, mav.STORAGE_STATUS_READY, STORAGE_MIB, used, STORAGE_MIB - used,
        100.0, 50.0, mav.STORAGE_TYPE_SD, b"sim", 0)


def camera_capture_status(node):
    v = node.vehicle
    s = v.payload.camera.status(v.t_us)
    image = 3 if s.interval_s > 0 else 0
    rec = (v.t_us - s.video_t0_us) // 1000 if s.video else 0
    return mav.MAVLink_camera_capture_status_message(
        _ms(node), image, 1 if s.video else 0, s.interval_s, rec & 0xFFFFFFFF,
        STORAGE_MIB - s.image_count * 4.0, s.image_count, 0)


def gimbal_manager_information(node):
    lim_p, lim_y = node.vehicle.payload.gimbal.limits()
    return mav.MAVLink_gimbal_manager_information_message(
        _ms(node), _GMB_CAPS, GIMBAL_DEVICE_ID, 0.0, 0.0, -lim_p, lim_p, -lim_y, lim_y)


def gimbal_manager_status(node):
    g = node.vehicle.payload.gimbal
    flags = mav.GIMBAL_MANAGER_FLAGS_ROLL_LOCK | mav.GIMBAL_MANAGER_FLAGS_PITCH_LOCK | \
        (mav.GIMBAL_MANAGER_FLAGS_YAW_LOCK if g.yaw_lock else 0)
    sysid, compid = node.camera.control
    return mav.MAVLink_gimbal_manager_status_message(_ms(node), flags, GIMBAL_DEVICE_ID,
                                                     sysid, compid, 0, 0)


def gimbal_device_attitude_status(node):
    v = node.vehicle
    g = v.payload.gimbal
    flags = (mav.GIMBAL_DEVICE_FLAGS_ROLL_LOCK | mav.GIMBAL_DEVICE_FLAGS_PITCH_LOCK |
             mav.GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME |
             (mav.GIMBAL_DEVICE_FLAGS_YAW_LOCK if g.yaw_lock else 0))
    return mav.MAVLink_gimbal_device_attitude_status_message(
        0, 0, _ms(node), flags, list(g.q_rel()), 0.0, g.rate[0], g.rate[1], 0,
        v.state.euler[2], math.nan, GIMBAL_DEVICE_ID)


_CAMERA_MESSAGES = {mav.MAVLINK_MSG_ID_CAMERA_INFORMATION: camera_information,
                    mav.MAVLINK_MSG_ID_CAMERA_SETTINGS: camera_settings,
                    mav.MAVLINK_MSG_ID_STORAGE_INFORMATION: storage_information,
                    mav.MAVLINK_MSG_ID_CAMERA_CAPTURE_STATUS: camera_capture_status}
_LEGACY_REQUESTS = {mav.MAV_CMD_REQUEST_CAMERA_INFORMATION: camera_information,
                    mav.MAV_CMD_REQUEST_CAMERA_SETTINGS: camera_settings,
                    mav.MAV_CMD_REQUEST_STORAGE_INFORMATION: storage_information,
                    mav.MAV_CMD_REQUEST_CAMERA_CAPTURE_STATUS: camera_capture_status}


def on_event(node, ev) -> None:
    """A photo (a "camera_image" event): CAMERA_TRIGGER from the autopilot (PX4's
    camera_trigger) and CAMERA_IMAGE_CAPTURED from the camera."""
    if ev.kind != "camera_image":
        return
    d = ev.data
    node.broadcast(mav.MAVLink_camera_trigger_message(int(d["t_us"]), int(d["index"])))
    node.camera.broadcast(mav.MAVLink_camera_image_captured_message(
        (int(d["t_us"]) // 1000) & 0xFFFFFFFF, node.epoch_us + int(d["t_us"]), 0,
        int(round(d["lat_deg"] * 1e7)), int(round(d["lon_deg"] * 1e7)),
        int(round(d["alt_amsl"] * 1000)), int(round(d["alt_rel"] * 1000)),
        [float(x) for x in d["q_ned"]], int(d["index"]), 1, b""))


# --- commands to the camera component --------------------------------------------------

def _result(node, r) -> int:
    if r.ok:
        return ACCEPTED
    node.statustext(Severity.WARNING, r.reason)
    return TEMP_REJECTED if r.temporary else DENIED


def _camera_command(node, c: Cmd) -> int:
    pl = node.vehicle.payload
    k = c.command
    if k == mav.MAV_CMD_REQUEST_MESSAGE:
        fn = _CAMERA_MESSAGES.get(int(c.finite(1, "message id")))
        if fn is None:
            return UNSUPPORTED
        c.after.append(fn(node))
        return ACCEPTED
    if k in _LEGACY_REQUESTS:
        c.after.append(_LEGACY_REQUESTS[k](node))
        return ACCEPTED
    if k == mav.MAV_CMD_IMAGE_START_CAPTURE:
        interval = c.opt(2, "interval", zero_is_default=False) or 0.0
        count = c.opt(3, "total images", zero_is_default=False) or 0.0
        if interval < 0 or count < 0 or count != int(count):
            raise Denied(f"param2/3 (interval {interval:g} s, count {count:g}) must be >= 0")
        if interval == 0 and count == 0:
            count = 1.0
        return _result(node, pl.capture(interval, int(count)))
    if k == mav.MAV_CMD_IMAGE_STOP_CAPTURE:
        return _result(node, pl.stop_capture())
    if k in (mav.MAV_CMD_VIDEO_START_CAPTURE, mav.MAV_CMD_VIDEO_STOP_CAPTURE):
        return _result(node, pl.video(k == mav.MAV_CMD_VIDEO_START_CAPTURE))
    if k == mav.MAV_CMD_SET_CAMERA_MODE:
        return _result(node, pl.camera_setting(mode=c.finite(2, "camera mode")))
    if k == mav.MAV_CMD_SET_CAMERA_ZOOM:
        return _result(node, pl.camera_setting(zoom=c.finite(2, "zoom value")))
    if k == mav.MAV_CMD_SET_CAMERA_FOCUS:
        return _result(node, pl.camera_setting(focus=c.finite(2, "focus value")))
    if k in (mav.MAV_CMD_STORAGE_FORMAT, mav.MAV_CMD_RESET_CAMERA_SETTINGS):
        return ACCEPTED
    return UNSUPPORTED


def handle_command(node, msg, ctx) -> None:
    """A COMMAND_LONG / COMMAND_INT addressed to the camera component: one COMMAND_ACK
    from it, then the answers."""
    if getattr(msg, "target_system", 0) not in (0, node.sysid):
        return
    if msg.get_type() == "COMMAND_INT":
        p = (0.0, msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z)
        c = Cmd(msg.command, p, True, msg.frame, ctx)
    else:
        p = (0.0, msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6,
             msg.param7)
        c = Cmd(msg.command, p, False, 0, ctx)
    try:
        result = _camera_command(node, c)
    except Denied as e:
        node.statustext(Severity.WARNING, f"Camera command {c.command} denied: {e}")
        result, c.after = DENIED, []
    except Exception as e:      # a bug still gets its one ACK
        node.log_error(f"camera command {c.command}", e)
        result, c.after = FAILED, []
    node.camera.reply(ctx, mav.MAVLink_command_ack_message(c.command, result, 0, 0,
                                                           ctx.sysid, ctx.compid))
    for m in c.after:
        node.camera.reply(ctx, m)


# --- commands to the autopilot (rows merged into commands.TABLE) -----------------------

def _local(node, c: Cmd):
    """The global point of a command (p5/p6 lat/lon, p7 altitude AMSL, or x/y degE7 and z
    in c.frame for COMMAND_INT) in local NED [m]."""
    v = node.vehicle
    if c.is_int:
        lat, lon, z = c.p[5] * 1e-7, c.p[6] * 1e-7, float(c.p[7])
        alt = z + v.home.alt_amsl if c.frame in (3, 6, 10, 11) else z
    else:
        lat, lon, alt = c.finite(5, "latitude"), c.finite(6, "longitude"), c.finite(7, "altitude")
    if not (math.isfinite(alt) and -90 <= lat <= 90 and -180 <= lon <= 180):
        raise Denied(f"position {lat:g}/{lon:g}/{alt:g} is not a position")
    return v.home.lla_to_ned(lat, lon, alt)


def cmd_trigg_dist(node, c: Cmd) -> int:
    d = c.finite(1, "distance")
    if d < 0:
        raise Denied(f"param1 (distance) must be >= 0 m, got {d:g}")
    return _result(node, node.vehicle.payload.trigger_distance(d, c.opt(3, "trigger") == 1.0))


def cmd_trigg_interval(node, c: Cmd) -> int:
    ms = c.finite(1, "interval")
    if ms < 0:
        raise Denied(f"param1 (interval) must be >= 0 ms, got {ms:g}")
    return _result(node, node.vehicle.payload.trigger_interval(ms / 1000.0))


def cmd_digicam(node, c: Cmd) -> int:
    if (c.opt(5, "shoot") or 0.0) > 0:
        return _result(node, node.vehicle.payload.capture(0.0, 1))
    return ACCEPTED


def cmd_trigger_control(node, c: Cmd) -> int:
    if c.opt(1, "enable", zero_is_default=False) == 0.0:
        pl = node.vehicle.payload
        pl.stop_capture()
        pl.trigger_distance(0.0, False)
    return ACCEPTED


def cmd_image_start(node, c: Cmd) -> int:
    return _camera_command(node, c)     # PX4's camera_trigger takes it on the autopilot too


def cmd_gimbal_pitchyaw(node, c: Cmd) -> int:
    pitch = c.opt(1, "pitch", zero_is_default=False)
    yaw = c.opt(2, "yaw", zero_is_default=False)
    flags = int(c.p[5]) if math.isfinite(c.p[5]) else 0
    return _result(node, node.vehicle.payload.gimbal_angles(
        pitch, yaw, bool(flags & mav.GIMBAL_MANAGER_FLAGS_YAW_LOCK)))


def cmd_gimbal_configure(node, c: Cmd) -> int:
    sysid = c.opt(1, "primary sysid", zero_is_default=False)
    compid = c.opt(2, "primary compid", zero_is_default=False)
    if sysid is not None and sysid >= 0 and compid is not None and compid >= 0:
        node.camera.control = (int(sysid), int(compid))   # -1/-2/-3: leave / release
    elif sysid == -3 or (sysid is not None and sysid < 0 and node.camera.control[0] ==
                         c.ctx.sysid):
        node.camera.control = (0, 0)
    return ACCEPTED


def cmd_mount_control(node, c: Cmd) -> int:
    return _result(node, node.vehicle.payload.gimbal_angles(
        c.opt(1, "pitch", zero_is_default=False), c.opt(3, "yaw", zero_is_default=False)))


def cmd_roi_location(node, c: Cmd) -> int:
    return _result(node, node.vehicle.payload.gimbal_roi(_local(node, c)))


def cmd_roi_none(node, c: Cmd) -> int:
    return _result(node, node.vehicle.payload.gimbal_roi(None))


def cmd_set_servo(node, c: Cmd) -> int:
    n, pwm = c.finite(1, "instance"), c.finite(2, "PWM")
    if n != int(n):
        raise Denied(f"param1 (instance) must be an integer, got {n:g}")
    return _result(node, node.vehicle.payload.set_servo(int(n), pwm))


def cmd_set_actuator(node, c: Cmd) -> int:
    vals = [c.opt(i, f"actuator {i}", zero_is_default=False) for i in range(1, 7)]
    return _result(node, node.vehicle.payload.set_actuators(
        [math.nan if v is None else v for v in vals]))


def cmd_land_start(node, c: Cmd) -> int:
    r = node.vehicle.mission_land_start()
    if r.ok:
        return ACCEPTED
    node.explain_refusal(r.reason)
    return TEMP_REJECTED if r.temporary else FAILED


COMMANDS = {
    mav.MAV_CMD_DO_SET_CAM_TRIGG_DIST: cmd_trigg_dist,
    mav.MAV_CMD_DO_SET_CAM_TRIGG_INTERVAL: cmd_trigg_interval,
    mav.MAV_CMD_DO_DIGICAM_CONTROL: cmd_digicam,
    mav.MAV_CMD_DO_TRIGGER_CONTROL: cmd_trigger_control,
    mav.MAV_CMD_IMAGE_START_CAPTURE: cmd_image_start,
    mav.MAV_CMD_IMAGE_STOP_CAPTURE: cmd_image_start,
    mav.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW: cmd_gimbal_pitchyaw,
    mav.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE: cmd_gimbal_configure,
    mav.MAV_CMD_DO_MOUNT_CONTROL: cmd_mount_control,
    mav.MAV_CMD_DO_MOUNT_CONFIGURE: lambda node, c: ACCEPTED,
    mav.MAV_CMD_DO_SET_ROI_LOCATION: cmd_roi_location,
    mav.MAV_CMD_DO_SET_ROI_NONE: cmd_roi_none,
    mav.MAV_CMD_DO_SET_SERVO: cmd_set_servo,
    mav.MAV_CMD_DO_SET_ACTUATOR: cmd_set_actuator,
    mav.MAV_CMD_DO_LAND_START: cmd_land_start,
}
