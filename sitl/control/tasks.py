"""Flight tasks: how each commander mode turns the vehicle state (and sticks / offboard
setpoints) into a `Setpoint` for the controller, at the outer-loop rate. The commander
chooses the task; a task only writes setpoints and says when it is done.

Local NED [m], yaw [rad]. Heights are positive up (h = -z) above home.
"""
from __future__ import annotations

import math

from sitl.control import setpoint as spk
from sitl.control.attitude import quat_from_euler, yaw_of
from sitl.control.trajectory import wrap_pi

NAN = math.nan


class Limits:
    """Cached parameter values used by the tasks (refreshed on every param change)."""

    def __init__(self, params, m: float, g: float, f_max: float) -> None:
        self.m, self.g, self.f_max = m, g, f_max
        self.speed_override = NAN       # DO_CHANGE_SPEED [m/s] (NaN: MPC_XY_CRUISE)
        self.refresh(params)

    def refresh(self, p) -> None:
        self.cruise = p["MPC_XY_CRUISE"]
        self.xy_vel_max = p["MPC_XY_VEL_MAX"]
        self.acc_hor = p["MPC_ACC_HOR"]
        self.acc_hor_max = p["MPC_ACC_HOR_MAX"]
        self.vel_manual = p["MPC_VEL_MANUAL"]
        self.v_up = p["MPC_Z_V_AUTO_UP"]
        self.v_dn = p["MPC_Z_V_AUTO_DN"]
        self.v_up_max = p["MPC_Z_VEL_MAX_UP"]
        self.v_dn_max = p["MPC_Z_VEL_MAX_DN"]
        self.acc_up = p["MPC_ACC_UP_MAX"]
        self.acc_dn = p["MPC_ACC_DOWN_MAX"]
        self.tko_speed = p["MPC_TKO_SPEED"]
        self.land_speed = p["MPC_LAND_SPEED"]
        self.land_alt1 = p["MPC_LAND_ALT1"]
        self.land_alt2 = p["MPC_LAND_ALT2"]
        self.yawrate_auto = math.radians(p["MPC_YAWRAUTO_MAX"])
        self.yawrate_man = math.radians(p["MPC_MAN_Y_MAX"])
        self.tilt_man = math.radians(p["MPC_MAN_TILT_MAX"])
        self.dz = p["MPC_HOLD_DZ"]
        self.expo_xy = p["MPC_XY_MAN_EXPO"]
        self.expo_z = p["MPC_Z_MAN_EXPO"]
        self.expo_yaw = p["MPC_YAW_EXPO"]
        self.thr_min = p["MPC_THR_MIN"]
        self.thr_max = p["MPC_THR_MAX"]
        self.alt_rad = p["NAV_MC_ALT_RAD"]

    @property
    def speed(self) -> float:
        """Auto-mode horizontal cruise speed [m/s]: a DO_CHANGE_SPEED / reposition speed
        (or MPC_XY_CRUISE), never above MPC_XY_VEL_MAX, as PX4's FlightTaskAuto clamps it."""
        v = self.cruise if math.isnan(self.speed_override) else self.speed_override
        return v if v < self.xy_vel_max else self.xy_vel_max


def expo(x: float, e: float, dz: float = 0.0) -> float:
    """PX4 stick expo with deadzone: x in [-1, 1] -> [-1, 1]."""
    x = -1.0 if x < -1.0 else (1.0 if x > 1.0 else x)
    if dz > 0.0:
        if abs(x) < dz:
            return 0.0
        x = (x - math.copysign(dz, x)) / (1.0 - dz)
    return (1.0 - e) * x + e * x * x * x


class Sticks:
    """Latest manual-control input: roll, pitch (+ = forward), yaw (+ = right), throttle
    (-1 min .. +1 max), each in [-1, 1]; t_us when received (sim time)."""

    def __init__(self) -> None:
        self.roll = self.pitch = self.yaw = 0.0
        self.throttle = -1.0
        self.t_us = -1


# --- autonomous -----------------------------------------------------------------------
class GotoTask:
    """Fly the shaped setpoint to a target point and hold there (Hold, reposition, the
    legs of RTL and missions). yaw NaN: keep the heading."""

    def __init__(self, x, y, z, yaw=NAN, v_z=None) -> None:
        self.tx, self.ty, self.tz, self.tyaw = x, y, z, yaw
        self.v_z = v_z                 # takeoff climb rate [m/s] (below MPC_LAND_ALT1)

    def enter(self, c, st) -> None:
        if math.isnan(self.tyaw):
            self.tyaw = c.shaper.yaw

    def reached(self, st, rad_xy: float, rad_z: float) -> bool:
        x, y, z = st.pos_ned
        return math.hypot(x - self.tx, y - self.ty) <= rad_xy and abs(z - self.tz) <= rad_z

    def update(self, c, st, dt) -> None:
        L, s = c.lim, c.shaper
        s.step_xy(self.tx, self.ty, L.speed, L.acc_hor, dt)
        v_up = L.v_up
        if self.v_z is not None and -st.pos_ned[2] < L.land_alt1:
            v_up = self.v_z    # PX4: takeoffs climb at MPC_TKO_SPEED below MPC_LAND_ALT1
        s.step_z(self.tz, v_up, L.v_dn, L.acc_up, L.acc_dn, dt)
        s.step_yaw(self.tyaw, L.yawrate_auto, dt)
        c.sp.trajectory(s.x, s.y, s.z, s.vx, s.vy, s.vz, s.ax, s.ay, s.az, s.yaw, s.yawspeed)


def stopping_point(c, st):
    """Where the vehicle comes to rest braking at MPC_ACC_HOR from its current velocity."""
    x, y, z = st.pos_ned
    vx, vy, vz = st.v_ned
    v = math.hypot(vx, vy)
    k = v / (2.0 * c.lim.acc_hor) if v > 0.0 else 0.0
    kz = abs(vz) / (2.0 * c.lim.acc_dn)
    return x + vx * k, y + vy * k, z + vz * kz


class LandTask:
    """Hold the horizontal position, descend at MPC_Z_V_AUTO_DN above MPC_LAND_ALT1,
    MPC_LAND_SPEED below MPC_LAND_ALT2 (linear in between) until the land detector says
    landed."""

    def __init__(self, x=NAN, y=NAN) -> None:
        self.tx, self.ty = x, y

    def enter(self, c, st) -> None:
        if math.isnan(self.tx):
            self.tx, self.ty, _ = stopping_point(c, st)
        self.tyaw = c.shaper.yaw

    def descent_speed(self, L, h: float) -> float:
        if h >= L.land_alt1:
            return L.v_dn
        if h <= L.land_alt2 or L.land_alt1 <= L.land_alt2:
            return L.land_speed
        f = (h - L.land_alt2) / (L.land_alt1 - L.land_alt2)
        return L.land_speed + f * (L.v_dn - L.land_speed)

    def update(self, c, st, dt) -> None:
        L, s = c.lim, c.shaper
        s.step_xy(self.tx, self.ty, L.speed, L.acc_hor, dt)
        s.step_vz(self.descent_speed(L, -st.pos_ned[2]), L.acc_up, L.acc_dn, dt)
        s.z = st.pos_ned[2]          # velocity-controlled: the point follows the vehicle
        s.step_yaw(self.tyaw, L.yawrate_auto, dt)
        c.sp.trajectory(s.x, s.y, NAN, s.vx, s.vy, s.vz, s.ax, s.ay, s.az, s.yaw, 0.0)
        c.sp.landing = True


class RtlTask:
    """PX4 RTL: climb to RTL_RETURN_ALT (if lower), return over home, descend to
    RTL_DESCEND_ALT, wait RTL_LAND_DELAY, land."""

    def __init__(self) -> None:
        self.phase = "climb"
        self.leg = None
        self.t_wait = 0.0

    def return_height(self, c, st) -> float:
        """PX4's return altitude above home [m]: RTL_RETURN_ALT, lowered inside
        RTL_MIN_DIST to the cone RTL_CONE_ANG, at least 2 NAV_ACC_RAD away from home (2 x the
        distance inside NAV_ACC_RAD); never below the current height."""
        p = c.params
        hn, he, _ = c.home_ned
        dist = math.hypot(st.pos_ned[0] - hn, st.pos_ned[1] - he)
        acc = p["NAV_ACC_RAD"]
        if dist <= acc:
            h = 2.0 * dist
        else:
            h = p["RTL_RETURN_ALT"]
            cone = p["RTL_CONE_ANG"]
            if cone > 0 and dist <= p["RTL_MIN_DIST"]:
                h = min(h, dist / math.tan(math.radians(min(max(cone, 1), 89))))
            h = max(h, 2.0 * acc)
        return max(h, -st.pos_ned[2])

    def enter(self, c, st) -> None:
        x, y, z = stopping_point(c, st)
        h = self.return_height(c, st)
        self.h_return = h
        self.leg = GotoTask(x, y, -h)
        self.leg.enter(c, st)
        self.phase = "climb"

    def update(self, c, st, dt) -> None:
        L = c.lim
        hn, he, _ = c.home_ned
        if self.phase == "climb" and self.leg.reached(st, 1e9, L.alt_rad):
            self.phase = "return"
            dn, de = hn - st.pos_ned[0], he - st.pos_ned[1]
            yaw = math.atan2(de, dn) if math.hypot(dn, de) > 2.0 else c.shaper.yaw
            self.leg = GotoTask(hn, he, -self.h_return, yaw)
            self.leg.enter(c, st)
        elif self.phase == "return" and self.leg.reached(st, 1.0, L.alt_rad):
            self.phase = "descend"
            h = min(self.h_return, c.params["RTL_DESCEND_ALT"])
            self.leg = GotoTask(hn, he, -h, c.shaper.yaw)
            self.leg.enter(c, st)
            self.t_wait = 0.0
        elif self.phase == "descend" and self.leg.reached(st, 1.0, L.alt_rad):
            delay = c.params["RTL_LAND_DELAY"]
            self.t_wait += dt
            if delay >= 0.0 and self.t_wait >= delay:
                self.phase = "land"
                self.leg = LandTask(hn, he)
                self.leg.enter(c, st)
        self.leg.update(c, st, dt)


# --- manual ---------------------------------------------------------------------------
class ManualTask:
    """STABILIZED / MANUAL (tilt from sticks, throttle -> thrust), ALTCTL (tilt from sticks,
    throttle -> climb rate, altitude held when centred), POSCTL (sticks -> horizontal
    velocity in the heading frame, position held when centred). Yaw stick -> yaw rate."""

    def __init__(self, kind: str) -> None:
        self.kind = kind         # "stab", "alt", "pos"

    def enter(self, c, st) -> None:
        x, y, z = st.pos_ned
        c.shaper.reset(x, y, z, *st.v_ned, yaw=c.shaper.yaw)
        self.hold_xy = None

    def update(self, c, st, dt) -> None:
        L, s, k, sp = c.lim, c.shaper, c.sticks, c.sp
        yawrate = expo(k.yaw, L.expo_yaw, L.dz) * L.yawrate_man
        s.yaw = wrap_pi(s.yaw + yawrate * dt)
        if self.kind == "stab":
            roll = expo(k.roll, 0.0) * L.tilt_man
            pitch = -expo(k.pitch, 0.0) * L.tilt_man    # stick forward = nose down
            sp.kind = spk.ATTITUDE
            sp.qw, sp.qx, sp.qy, sp.qz = quat_from_euler(roll, pitch, s.yaw)
            z = (k.throttle + 1.0) * 0.5
            hover = L.m * L.g / (4.0 * L.f_max)
            frac = (L.thr_min + (hover - L.thr_min) * 2.0 * z if z < 0.5
                    else hover + (L.thr_max - hover) * (2.0 * z - 1.0))
            sp.thrust = frac * 4.0 * L.f_max
            sp.yawspeed = yawrate
            sp.landing = z < 0.25
            return
        # vertical: climb-rate stick, hold altitude when centred
        zs = expo(k.throttle, L.expo_z, L.dz)
        vz = -zs * L.v_up_max if zs > 0.0 else -zs * L.v_dn_max
        if zs == 0.0:
            s.step_z(s.z, L.v_up_max, L.v_dn_max, L.acc_up, L.acc_dn, dt)
        else:
            s.step_vz(vz, L.acc_up, L.acc_dn, dt)
        sp.landing = zs < -0.5
        if self.kind == "alt":
            # PX4 ManualAltitude: sticks -> tilt, expressed as acceleration feed-forward
            cy, sy = math.cos(s.yaw), math.sin(s.yaw)
            fwd = math.tan(expo(k.pitch, 0.0) * L.tilt_man) * L.g
            right = math.tan(expo(k.roll, 0.0) * L.tilt_man) * L.g
            sp.trajectory(NAN, NAN, s.z, NAN, NAN, s.vz, fwd * cy - right * sy,
                          fwd * sy + right * cy, s.az, s.yaw, yawrate)
            return
        xs, ys = expo(k.pitch, L.expo_xy, L.dz), expo(k.roll, L.expo_xy, L.dz)
        cy, sy = math.cos(s.yaw), math.sin(s.yaw)
        if xs == 0.0 and ys == 0.0:
            if self.hold_xy is None:
                self.hold_xy = stopping_point(c, st)[:2]
            s.step_xy(self.hold_xy[0], self.hold_xy[1], L.vel_manual, L.acc_hor_max, dt)
        else:
            self.hold_xy = None
            wx = (xs * cy - ys * sy) * L.vel_manual
            wy = (xs * sy + ys * cy) * L.vel_manual
            dvx, dvy = wx - s.vx, wy - s.vy
            dv = math.hypot(dvx, dvy)
            lim = L.acc_hor_max * dt
            if dv > lim:
                dvx, dvy = dvx / dv * lim, dvy / dv * lim
            s.vx += dvx
            s.vy += dvy
            s.ax, s.ay = dvx / dt, dvy / dt
            s.x, s.y = st.pos_ned[0] + s.vx * dt, st.pos_ned[1] + s.vy * dt
        sp.trajectory(s.x, s.y, s.z, s.vx, s.vy, s.vz, s.ax, s.ay, s.az, s.yaw, yawrate)


def _finite3(t):
    """A 3-vector with non-finite entries as NaN (uncontrolled); None -> all NaN."""
    if t is None:
        return (NAN, NAN, NAN)
    return tuple(x if math.isfinite(x) else NAN for x in t)


class OffboardTask:
    """Pass the latest OffboardSetpoint through (PX4 feeds offboard setpoints to the
    controllers unshaped)."""

    def enter(self, c, st) -> None:
        pass

    def update(self, c, st, dt) -> None:
        o, sp, s = c.offboard, c.sp, c.shaper
        if o.q_frd_ned is not None or o.body_rates_frd is not None:
            t = o.thrust if o.thrust is not None and math.isfinite(o.thrust) else 0.5
            thrust = min(max(t, 0.0), 1.0) * 4.0 * c.lim.f_max      # [0, 1] of 4 f_max
            if o.q_frd_ned is not None:
                q = o.q_frd_ned
                n = math.sqrt(sum(x * x for x in q)) if all(map(math.isfinite, q)) else 0.0
                if n > 1e-6:           # a degenerate quaternion keeps the last attitude
                    sp.qw, sp.qx, sp.qy, sp.qz = (x / n for x in q)
                    s.yaw = yaw_of(sp.qw, sp.qx, sp.qy, sp.qz)
                sp.kind = spk.ATTITUDE
            else:
                sp.kind = spk.RATES
                sp.p, sp.q, sp.r = (x if math.isfinite(x) else 0.0 for x in o.body_rates_frd)
            sp.thrust = thrust
            sp.yawspeed = 0.0
            return
        p = _finite3(o.position_ned)
        v = _finite3(o.velocity_ned)
        a = _finite3(o.accel_ned)
        if all(math.isnan(x) for x in p + v + a):   # nothing usable: hold where it is
            p = st.pos_ned
        yr = o.yaw_rate if o.yaw_rate is not None and math.isfinite(o.yaw_rate) else 0.0
        if o.yaw is not None and math.isfinite(o.yaw):
            s.yaw = wrap_pi(o.yaw)
        else:
            s.yaw = wrap_pi(s.yaw + yr * dt)
        sp.trajectory(*p, *v, *a, s.yaw, yr)
        s.x, s.y, s.z = st.pos_ned
