"""Position and velocity loops (PX4 mc_pos_control / PositionControl structure):
position P -> velocity setpoint (feed-forward first, limits MPC_XY_VEL_MAX,
MPC_Z_VEL_MAX_UP/DN) -> velocity PID with anti-windup -> acceleration setpoint ->
thrust vector with hover feed-forward m*g, tilt limit MPC_TILTMAX_AIR, thrust limits with
vertical priority and tracking anti-windup horizontally.

Everything in local NED; NaN in a setpoint axis means "not controlled" (see setpoint.py).
Optionally the vertical axis uses the paper's adaptive backstepping law (adaptive.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from sitl.control.adaptive import AdaptiveAltitude, AdaptiveGains

_isnan = math.isnan


def _limit_xy(v0x, v0y, v1x, v1y, vmax):
    """v0 + v1 limited to norm vmax, keeping v1 (the feed-forward) first (PX4 constrainXY)."""
    sx, sy = v0x + v1x, v0y + v1y
    if sx * sx + sy * sy <= vmax * vmax:
        return sx, sy
    n1 = math.hypot(v1x, v1y)
    if n1 >= vmax:
        return v1x / n1 * vmax, v1y / n1 * vmax
    # solve |v1 + s v0| = vmax for s in [0, 1]
    a = v0x * v0x + v0y * v0y
    b = 2.0 * (v0x * v1x + v0y * v1y)
    c = n1 * n1 - vmax * vmax
    s = (-b + math.sqrt(max(b * b - 4.0 * a * c, 0.0))) / (2.0 * a) if a > 0.0 else 0.0
    return v1x + s * v0x, v1y + s * v0y


@dataclass(frozen=True)
class PositionGains:
    """Gains and limits of the position/velocity loops (MPC_*, CTL_ALT_MODE), built from
    the parameters by `sitl.control.controller`."""
    kp_xy: float                          # [1/s] velocity per m of position error
    kp_z: float                           # [1/s]
    kv_xy: tuple[float, float, float]     # velocity P [1/s], I [1/s^2], D [1]
    kv_z: tuple[float, float, float]      # same, vertical
    vmax_xy: float                        # [m/s]
    vmax_up: float                        # [m/s]
    vmax_dn: float                        # [m/s]
    tilt_max: float                       # [rad]
    thr_min: float                        # [1] collective limits, fractions of 4 f_max
    thr_max: float
    thr_xy_margin: float                  # [1] horizontal margin kept, fraction of 4 f_max
    adaptive: bool                        # vertical axis by the adaptive law (adaptive.py)


class PositionController:
    """(pos, vel, setpoint) -> thrust vector NED [N] (pointing up: td < 0).

    m [kg], g [m/s^2], thrust_max_total (4 f_max) [N] and k_t [N s/m] describe the plant;
    the gains are a required `PositionGains` and `AdaptiveGains` (no built-in numbers)."""

    def __init__(self, m: float, g: float, thrust_max_total: float, k_t: float,
                 gains: PositionGains, alt_gains: AdaptiveGains) -> None:
        self.m, self.g = m, g
        self.thrust_max_total = thrust_max_total      # 4 f_max [N]
        self.adaptive = AdaptiveAltitude(m, g, k_t, alt_gains)
        self.set_gains(gains, alt_gains)
        self.reset()

    def set_gains(self, gains: PositionGains, alt_gains: AdaptiveGains) -> None:
        """New gains and limits (not on the hot path); integrators are kept."""
        self.gains = gains
        self.kp_xy, self.kp_z = gains.kp_xy, gains.kp_z
        self.kv_xy, self.kv_z = gains.kv_xy, gains.kv_z
        self.vmax_xy, self.vmax_up, self.vmax_dn = gains.vmax_xy, gains.vmax_up, gains.vmax_dn
        self.tilt_max = gains.tilt_max
        t = self.thrust_max_total
        self.thr_min = gains.thr_min * t                # [N]
        self.thr_max = gains.thr_max * t                # [N]
        self.thr_xy_margin = gains.thr_xy_margin * t    # [N]
        self.use_adaptive = gains.adaptive
        self.adaptive.set_gains(alt_gains)

    def reset(self) -> None:
        """Clear integrators and derivative memory (before takeoff)."""
        self.int_x = self.int_y = self.int_z = 0.0      # [m/s^2]
        self._pvx = self._pvy = self._pvz = 0.0
        self.vel_sp = (0.0, 0.0, 0.0)
        self.acc_sp = (0.0, 0.0, 0.0)
        self.adaptive.reset()

    def update(self, x, y, z, vx, vy, vz, sp, cos_tilt: float, dt: float, integrate: bool):
        """x..vz: NED position [m] and velocity [m/s]; sp: a TRAJECTORY Setpoint;
        cos_tilt: current R33 (for the adaptive law); dt [s]. Returns (tn, te, td) [N]."""
        nan = _isnan
        # --- position P -> velocity setpoint, feed-forward prioritised ---------------
        fx = 0.0 if nan(sp.vx) else sp.vx
        fy = 0.0 if nan(sp.vy) else sp.vy
        fz = 0.0 if nan(sp.vz) else sp.vz
        ctl_xy = not (nan(sp.x) or nan(sp.y))
        if ctl_xy:
            vsx, vsy = _limit_xy((sp.x - x) * self.kp_xy, (sp.y - y) * self.kp_xy, fx, fy,
                                 self.vmax_xy)
        elif not (nan(sp.vx) or nan(sp.vy)):
            vsx, vsy = _limit_xy(0.0, 0.0, fx, fy, self.vmax_xy)
        else:
            vsx = vsy = math.nan
        ctl_z = not nan(sp.z)
        if ctl_z:
            vsz = (sp.z - z) * self.kp_z + fz
        elif not nan(sp.vz):
            vsz = fz
        else:
            vsz = math.nan
        if not nan(vsz):
            vsz = -self.vmax_up if vsz < -self.vmax_up else (self.vmax_dn if vsz > self.vmax_dn else vsz)
        self.vel_sp = (vsx, vsy, vsz)
        # --- velocity PID -> acceleration setpoint -----------------------------------
        inv = 1.0 / dt
        dvx, dvy, dvz = (vx - self._pvx) * inv, (vy - self._pvy) * inv, (vz - self._pvz) * inv
        self._pvx, self._pvy, self._pvz = vx, vy, vz
        kp, ki, kd = self.kv_xy
        if nan(vsx):
            ex = ey = 0.0
            axs = ays = 0.0
        else:
            ex, ey = vsx - vx, vsy - vy
            axs = kp * ex + self.int_x - kd * dvx
            ays = kp * ey + self.int_y - kd * dvy
        if not nan(sp.ax):
            axs += sp.ax
        if not nan(sp.ay):
            ays += sp.ay
        kpz, kiz, kdz = self.kv_z
        if nan(vsz):
            ez = 0.0
            azs = 0.0
        else:
            ez = vsz - vz
            azs = kpz * ez + self.int_z - kdz * dvz
        if not nan(sp.az):
            azs += sp.az
        self.acc_sp = (axs, ays, azs)
        m, g = self.m, self.g
        # --- acceleration -> thrust vector (body z opposite to thrust) --------------
        bx, by, bz = -axs, -ays, g
        n = math.sqrt(bx * bx + by * by + bz * bz)
        bx, by, bz = bx / n, by / n, bz / n
        if bz < math.cos(self.tilt_max):
            h = math.hypot(bx, by)
            st = math.sin(self.tilt_max)
            bx, by, bz = bx / h * st, by / h * st, math.cos(self.tilt_max)
        if self.use_adaptive:
            # vertical thrust from the adaptive law, horizontal scaled by its estimate
            u1 = self.adaptive.update(-z, -vz, -sp.z, -fz if not nan(vsz) else math.nan,
                                      -(0.0 if nan(sp.az) else sp.az), cos_tilt,
                                      self.thr_min, self.thr_max, dt, integrate)
            tz = -u1 * (cos_tilt if cos_tilt > 0.2 else 0.2)
            collective = tz / bz
            ez = 0.0                               # the cascade's z integrator is unused
        else:
            tz = m * (azs - g)                     # hover feed-forward m*g
            collective = tz / bz
        if collective > -self.thr_min:
            collective = -self.thr_min
        tx, ty, tz = bx * collective, by * collective, bz * collective
        # --- anti-windup: vertical ----------------------------------------------------
        if (tz >= -self.thr_min and ez >= 0.0) or (tz <= -self.thr_max and ez <= 0.0):
            ez = 0.0
        # --- vertical priority within the thrust limit, horizontal margin kept -------
        tmax2 = self.thr_max * self.thr_max
        txy = math.hypot(tx, ty)
        keep = txy if txy < self.thr_xy_margin else self.thr_xy_margin
        tz_lim = -math.sqrt(max(tmax2 - keep * keep, 0.0))
        if tz < tz_lim:
            tz = tz_lim
        rest = tmax2 - tz * tz
        txy_max = math.sqrt(rest) if rest > 0.0 else 0.0
        if txy > txy_max:
            s = txy_max / txy
            tx, ty = tx * s, ty * s
        # --- tracking anti-windup horizontally ---------------------------------------
        if not nan(vsx):
            pax, pay = tx / m, ty / m
            if axs * axs + ays * ays > pax * pax + pay * pay:
                arw = 2.0 / kp if kp > 0.0 else 0.0
                ex -= arw * (axs - pax)
                ey -= arw * (ays - pay)
        if integrate:
            if not nan(vsx):
                self.int_x += ex * ki * dt
                self.int_y += ey * ki * dt
            if not nan(vsz):
                iz = self.int_z + ez * kiz * dt
                self.int_z = g if iz > g else (-g if iz < -g else iz)
        return tx, ty, tz
