"""Setpoint shaping for the autonomous modes (the role of PX4's flight-task trajectory
generators): the setpoint point moves towards a target with limited speed and
acceleration, decelerating to arrive at rest; it feeds the position loop with position,
velocity and acceleration feed-forward. Horizontal and vertical are shaped separately
(different limits, as in PX4). Yaw slews at a limited rate.

Local NED [m], [m/s], [m/s^2]; plain floats, updated in place.
"""
from __future__ import annotations

import math

from sitl.control.attitude import yaw_of
from sitl.model.frames import wrap_pi  # noqa: F401 (re-exported for the tasks)

_DEC = 0.9        # plan the braking with 90 % of the acceleration limit: arrive, not overshoot


class Shaper:
    def __init__(self) -> None:
        self.x = self.y = self.z = 0.0
        self.vx = self.vy = self.vz = 0.0
        self.ax = self.ay = self.az = 0.0
        self.yaw = 0.0
        self.yawspeed = 0.0

    def reset(self, x, y, z, vx=0.0, vy=0.0, vz=0.0, yaw=0.0) -> None:
        """Start from the vehicle's state (avoids a jump of the setpoint)."""
        self.x, self.y, self.z = x, y, z
        self.vx, self.vy, self.vz = vx, vy, vz
        self.ax = self.ay = self.az = 0.0
        self.yaw = yaw
        self.yawspeed = 0.0

    def reset_to(self, st) -> None:
        """Start at rest at the vehicle's position and heading (st: VehicleState)."""
        x, y, z = st.pos_ned
        self.reset(x, y, z, yaw=yaw_of(*st.q_frd_ned))

    def copy_from(self, o: "Shaper") -> None:
        """Continue from another trajectory state (a task taking over from the last)."""
        self.x, self.y, self.z = o.x, o.y, o.z
        self.vx, self.vy, self.vz = o.vx, o.vy, o.vz
        self.ax, self.ay, self.az = o.ax, o.ay, o.az
        self.yaw, self.yawspeed = o.yaw, o.yawspeed

    def step_xy(self, tx, ty, vmax, amax, dt) -> None:
        """Move the horizontal setpoint towards (tx, ty) [m]."""
        rx, ry = tx - self.x, ty - self.y
        dist = math.hypot(rx, ry)
        if dist < 1e-4 and self.vx * self.vx + self.vy * self.vy < 1e-6:
            self.x, self.y, self.vx, self.vy, self.ax, self.ay = tx, ty, 0.0, 0.0, 0.0, 0.0
            return
        vdes = min(vmax, math.sqrt(2.0 * _DEC * amax * dist), dist / dt)
        if dist > 1e-9:
            wx, wy = rx / dist * vdes, ry / dist * vdes
        else:
            wx = wy = 0.0
        dvx, dvy = wx - self.vx, wy - self.vy
        dv = math.hypot(dvx, dvy)
        lim = amax * dt
        if dv > lim:
            dvx, dvy = dvx / dv * lim, dvy / dv * lim
        self.vx += dvx
        self.vy += dvy
        self.ax, self.ay = dvx / dt, dvy / dt
        self.x += self.vx * dt
        self.y += self.vy * dt

    def step_z(self, tz, v_up, v_dn, a_up, a_dn, dt) -> None:
        """Move the vertical setpoint towards tz [m] (NED down)."""
        r = tz - self.z
        dist = abs(r)
        if dist < 1e-4 and abs(self.vz) < 1e-3:
            self.z, self.vz, self.az = tz, 0.0, 0.0
            return
        if r < 0.0:     # climbing
            vdes = -min(v_up, math.sqrt(2.0 * _DEC * a_dn * dist), dist / dt)
        else:
            vdes = min(v_dn, math.sqrt(2.0 * _DEC * a_up * dist), dist / dt)
        self.step_vz(vdes, a_up, a_dn, dt)

    def step_vz(self, vz_target, a_up, a_dn, dt) -> None:
        """Vertical velocity mode: slew vz towards vz_target [m/s], integrate z."""
        dv = vz_target - self.vz
        # accelerating upwards (dv < 0) is limited by a_up, downwards by a_dn
        lim = (a_up if dv < 0.0 else a_dn) * dt
        dv = -lim if dv < -lim else (lim if dv > lim else dv)
        self.vz += dv
        self.az = dv / dt
        self.z += self.vz * dt

    def step_yaw(self, target, rate_max, dt) -> None:
        """Slew the yaw setpoint towards target [rad] at up to rate_max [rad/s]."""
        e = wrap_pi(target - self.yaw)
        step = rate_max * dt
        if abs(e) <= step:
            self.yaw = wrap_pi(target)
            self.yawspeed = 0.0
        else:
            s = step if e > 0.0 else -step
            self.yaw = wrap_pi(self.yaw + s)
            self.yawspeed = s / dt
