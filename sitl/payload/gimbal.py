"""The simulated gimbal: a 2-axis (pitch, yaw) mount, stabilised in roll and pitch (the
camera stays level whatever the vehicle's tilt), its yaw following the vehicle's heading
unless locked to north (earth frame). It slews to each new setpoint at SIM_GMB_RATE and
stays within +-MNT_RANGE_PITCH/2, +-MNT_RANGE_YAW/2 (PX4's GIMBAL_MANAGER_INFORMATION).

Angles in rad; pitch + up (MAVLink: -90 deg is straight down); yaw + right (clockwise from
above), relative to the vehicle's heading (``yaw_rel``) or to north (``yaw_lock``).
"""
from __future__ import annotations

import math

from sitl.model.frames import euler_to_quat, wrap_pi


class Gimbal:
    def __init__(self, params) -> None:
        self.params = params
        self.pitch = 0.0            # [rad] current, earth-levelled
        self.yaw_rel = 0.0          # [rad] current, relative to the vehicle's heading
        self.pitch_sp = 0.0         # [rad] setpoint
        self.yaw_sp = 0.0           # [rad] setpoint: relative, or absolute when yaw_lock
        self.yaw_lock = False       # the yaw setpoint is absolute (north = 0)
        self.rate = (0.0, 0.0)      # [rad/s] pitch, yaw_rel rates of the last step
        self.roi = None             # (n, e, d) [m] local NED point looked at, or None

    def limits(self) -> tuple[float, float]:
        """(pitch, yaw) half ranges [rad]."""
        p = self.params
        return math.radians(p["MNT_RANGE_PITCH"]) / 2, math.radians(p["MNT_RANGE_YAW"]) / 2

    def set_angles(self, pitch: float | None, yaw: float | None, yaw_lock: bool = False) -> None:
        """New setpoint [rad] (None: keep that axis); cancels a ROI."""
        self.roi = None
        if pitch is not None:
            self.pitch_sp = pitch
        if yaw is not None:
            self.yaw_sp, self.yaw_lock = yaw, yaw_lock

    def point_at(self, roi) -> None:
        """Look at (n, e, d) [m, local NED] (None: stop; the angles stay where they are)."""
        self.roi = tuple(roi) if roi is not None else None
        if roi is None:
            self.pitch_sp, self.yaw_sp, self.yaw_lock = self.pitch, self.yaw_rel, False

    def neutral(self) -> None:
        self.set_angles(0.0, 0.0)

    def step(self, dt: float, pos_ned, vehicle_yaw: float) -> None:
        """Slew towards the setpoint for dt [s]; pos_ned [m] and vehicle_yaw [rad] place a
        ROI and an earth-locked yaw."""
        if self.roi is not None:
            dn, de = self.roi[0] - pos_ned[0], self.roi[1] - pos_ned[1]
            up = pos_ned[2] - self.roi[2]
            if math.hypot(dn, de) > 0.1:
                self.pitch_sp = math.atan2(up, math.hypot(dn, de))
                self.yaw_sp, self.yaw_lock = math.atan2(de, dn), True
        lim_p, lim_y = self.limits()
        p_sp = min(max(self.pitch_sp, -lim_p), lim_p)
        y_sp = wrap_pi(self.yaw_sp - vehicle_yaw) if self.yaw_lock else self.yaw_sp
        y_sp = min(max(y_sp, -lim_y), lim_y)
        step = math.radians(self.params["SIM_GMB_RATE"]) * dt
        dp = min(max(p_sp - self.pitch, -step), step)
        dy = min(max(y_sp - self.yaw_rel, -step), step)
        self.pitch += dp
        self.yaw_rel += dy
        self.rate = (dp / dt, dy / dt) if dt > 0 else (0.0, 0.0)

    def q_rel(self) -> tuple[float, float, float, float]:
        """Orientation (w, x, y, z): earth-levelled, yaw relative to the vehicle (as
        GIMBAL_DEVICE_ATTITUDE_STATUS with YAW_IN_VEHICLE_FRAME carries it)."""
        return euler_to_quat(0.0, self.pitch, self.yaw_rel)

