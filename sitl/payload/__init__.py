"""The vehicle's payload: a simulated camera (sitl/payload/camera.py), a gimbal
(sitl/payload/gimbal.py) and the spare output channels DO_SET_SERVO / DO_SET_ACTUATOR
drive. A core part owned by the vehicle, stepped at the outer-loop rate; no I/O. The
mission (camera and gimbal items) and the MAVLink commands (through `sitl.api.PayloadView`)
drive it; each photo is published as a "camera_image" event with its geotag, which the
MAVLink node turns into CAMERA_TRIGGER and CAMERA_IMAGE_CAPTURED and the Zenoh bridge into a
``sitl/<sysid>/camera`` sample.

Output channels: SERVO_OUTPUT_RAW carries the four motors on 1..4; DO_SET_SERVO servo n
(0..5, PX4's bound) sets channel 5 + n to its PWM value [us]; DO_SET_ACTUATOR actuators
1..6 (-1..1, NaN: unchanged) set channels 11..16 to 1500 + 500 x value [us].
"""
from __future__ import annotations

import math

from sitl.api import MissionItem, Result, Severity
from sitl.mission import items as I
from sitl.payload.camera import Camera, CameraStatus, Photo  # noqa: F401 (re-export)
from sitl.payload.gimbal import Gimbal
from sitl.model.frames import euler_to_quat

N_SPARE = 12          # output channels 5..16
PWM_DISARMED = 0      # a channel never set reads 0 (as PX4 reports unused outputs)


class Payload:
    """home: frames.Home (geodetic origin); emit(severity, text, kind, **data)."""

    def __init__(self, params, home, emit) -> None:
        self.params, self.home, self.emit = params, home, emit
        self.camera = Camera(params)
        self.gimbal = Gimbal(params)
        self.outputs: list[int] = [PWM_DISARMED] * N_SPARE    # [us] channels 5..16
        self.t_us = 0
        self.photos: list[Photo] = []        # every photo of this run (tests, logs)

    # --- the outer-loop step --------------------------------------------------------------
    def step(self, t_us: int, st, home_ned, dt: float) -> None:
        """st: VehicleState; home_ned [m]: home in the local frame (for alt_rel)."""
        self.t_us = t_us
        yaw = st.euler[2]
        self.gimbal.step(dt, st.pos_ned, yaw)
        for trig in self.camera.step(t_us, st.pos_ned):
            self._photo(trig, st, home_ned, yaw)

    def _photo(self, trig: str, st, home_ned, yaw: float) -> None:
        g = self.gimbal
        idx = self.camera.shot(st.t_us)
        q = euler_to_quat(0.0, g.pitch, yaw + g.yaw_rel)
        ph = Photo(idx, st.t_us, st.lat_deg, st.lon_deg, st.alt_amsl,
                   home_ned[2] - st.pos_ned[2], tuple(st.pos_ned), tuple(q), trig)
        self.photos.append(ph)
        self.emit(Severity.DEBUG, "", "camera_image", **ph._asdict())

    # --- requests (MAVLink commands and mission items) ---------------------------------
    def capture(self, interval_s: float, count: int) -> Result:
        """IMAGE_START_CAPTURE: interval_s [s] 0 and count 1: one photo; else every
        interval_s (count photos, 0 unlimited)."""
        if interval_s > 0.0:
            self.camera.start_interval(self.t_us, interval_s, count)
        else:
            self.camera.single()
        return Result.accept()

    def stop_capture(self) -> Result:
        self.camera.stop_interval()
        return Result.accept()

    def trigger_distance(self, dist_m: float, now: bool) -> Result:
        self.camera.set_distance(dist_m, now)
        return Result.accept()

    def trigger_interval(self, interval_s: float) -> Result:
        """DO_SET_CAM_TRIGG_INTERVAL [s] (0 off)."""
        if interval_s > 0.0:
            self.camera.start_interval(self.t_us, interval_s, 0)
        else:
            self.camera.stop_interval()
        return Result.accept()

    def video(self, on: bool) -> Result:
        self.camera.set_video(on, self.t_us)
        return Result.accept()

    def camera_setting(self, mode: float | None = None, zoom: float | None = None,
                       focus: float | None = None) -> Result:
        """SET_CAMERA_MODE (0 image, 1 video, 2 survey), _ZOOM / _FOCUS [%] 0..100."""
        c = self.camera
        if mode is not None:
            if mode not in (0, 1, 2):
                return Result.refuse(f"camera mode {mode:g} unknown (0 image, 1 video, 2 survey)")
            c.mode = int(mode)
        if zoom is not None:
            c.zoom = min(max(zoom, 0.0), 100.0)
        if focus is not None:
            c.focus = min(max(focus, 0.0), 100.0)
        return Result.accept()

    def gimbal_angles(self, pitch_deg: float | None, yaw_deg: float | None,
                      yaw_lock: bool = False) -> Result:
        """Point the gimbal: pitch [deg] (+ up), yaw [deg] relative to the heading, or to
        north with yaw_lock; None keeps an axis."""
        self.gimbal.set_angles(None if pitch_deg is None else math.radians(pitch_deg),
                               None if yaw_deg is None else math.radians(yaw_deg), yaw_lock)
        return Result.accept()

    def gimbal_roi(self, ned) -> Result:
        """Look at (n, e, d) [m, local NED]; None: stop."""
        self.gimbal.point_at(ned)
        return Result.accept()

    def set_servo(self, n: int, pwm: float) -> Result:
        if not (0 <= n <= 5 and abs(pwm) <= I.PWM_DEFAULT_MAX):
            return Result.refuse(f"servo {n} value {pwm:g} out of range (0..5, +-2150 us)")
        self.outputs[n] = int(round(pwm))
        return Result.accept()

    def set_actuators(self, values) -> Result:
        """DO_SET_ACTUATOR: values for actuators 1..6 in [-1, 1] (NaN: unchanged)."""
        for k, v in enumerate(values[:6]):
            if v is None or math.isnan(v):
                continue
            if not -1.0 <= v <= 1.0:
                return Result.refuse(f"actuator {k + 1} value {v:g} out of [-1, 1]")
        for k, v in enumerate(values[:6]):
            if v is not None and not math.isnan(v):
                self.outputs[6 + k] = int(round(1500 + 500 * v))
        return Result.accept()

    def mission_item(self, it: MissionItem, item_ned) -> None:
        """Carry out a camera / gimbal / output item of the mission (checked on upload).
        item_ned(it) gives a positional item's target [m, local NED]."""
        c, p = it.command, (0.0, it.param1, it.param2, it.param3, it.param4)
        opt = _opt
        if c == I.IMAGE_START_CAPTURE:
            self.capture(opt(p[2]) or 0.0, int(opt(p[3]) or 0))
        elif c == I.IMAGE_STOP_CAPTURE:
            self.stop_capture()
        elif c == I.DO_SET_CAM_TRIGG_DIST:
            self.trigger_distance(p[1], opt(p[3]) == 1.0)
        elif c == I.DO_SET_CAM_TRIGG_INTERVAL:
            self.trigger_interval(p[1] / 1000.0)        # param1 [ms]
        elif c == I.DO_TRIGGER_CONTROL:
            if opt(p[1]) == 0.0:           # param1 0: triggering off
                self.stop_capture()
                self.trigger_distance(0.0, False)
        elif c == I.DO_DIGICAM_CONTROL:
            if it.x > 0:                   # param5 "shoot" (x of a MAV_FRAME_MISSION item)
                self.capture(0.0, 1)
        elif c in (I.VIDEO_START_CAPTURE, I.VIDEO_STOP_CAPTURE):
            self.video(c == I.VIDEO_START_CAPTURE)
        elif c == I.SET_CAMERA_MODE:
            self.camera_setting(mode=opt(p[2]))
        elif c == I.SET_CAMERA_ZOOM:
            self.camera_setting(zoom=opt(p[2]))
        elif c == I.SET_CAMERA_FOCUS:
            self.camera_setting(focus=opt(p[2]))
        elif c == I.DO_GIMBAL_MANAGER_PITCHYAW:
            # param5 (x) GIMBAL_MANAGER_FLAGS: YAW_LOCK (16) = yaw relative to north
            self.gimbal_angles(opt(p[1]), opt(p[2]), bool(it.x & 16))
        elif c == I.DO_MOUNT_CONTROL:
            self.gimbal_angles(opt(p[1]), opt(p[3]))
        elif c == I.DO_SET_SERVO:
            self.set_servo(int(p[1]), p[2])
        elif c == I.DO_SET_ACTUATOR:
            self.set_actuators((p[1], p[2], p[3], p[4], math.nan, math.nan))
        elif c in (I.NAV_ROI, I.DO_SET_ROI, I.DO_SET_ROI_LOCATION) and \
                it.frame != I.FRAME_MISSION and not (c != I.DO_SET_ROI_LOCATION and
                                                     it.param1 == I.ROI_NONE):
            self.gimbal_roi(item_ned(it))
        elif c in I.ROI_CMDS:
            self.gimbal_roi(None)
        # DO_MOUNT_CONFIGURE, DO_GIMBAL_MANAGER_CONFIGURE, DO_CONTROL_VIDEO, OBLIQUE_SURVEY,
        # SET_CAMERA_SOURCE, DO_WINCH, DO_GRIPPER: accepted, nothing to simulate


def _opt(v: float) -> float | None:
    return None if v is None or math.isnan(v) else float(v)
