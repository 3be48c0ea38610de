"""Flight tasks: how each commander mode turns the vehicle state (and sticks / offboard
setpoints) into a `Setpoint` for the controller, at the outer-loop rate. The interface
(context in, own setpoint and events out) is in sitl/control/flight_task.py; the mission
task in sitl/mission/executor.py.

Local NED [m], yaw [rad]. Heights are positive up (h = -z) above home.
"""
from __future__ import annotations

import math

from sitl.control import setpoint as spk
from sitl.control.attitude import quat_from_euler, yaw_of
from sitl.control.flight_task import (NO_EVENTS, FlightTask, LegTask, Limits,  # noqa: F401
                                      Sticks, TaskContext, TaskEvent, stopping_point)
from sitl.control.offboard_limits import limit_accel, limit_velocity
from sitl.control.trajectory import wrap_pi

NAN = math.nan
GROUND_SP_D = 0.02      # [m] an offboard position this close above the ground (D) is on it


def expo(x: float, e: float, dz: float = 0.0) -> float:
    """PX4 stick expo with deadzone: x in [-1, 1] -> [-1, 1]."""
    x = -1.0 if x < -1.0 else (1.0 if x > 1.0 else x)
    if dz > 0.0:
        if abs(x) < dz:
            return 0.0
        x = (x - math.copysign(dz, x)) / (1.0 - dz)
    return (1.0 - e) * x + e * x * x * x


# --- autonomous -----------------------------------------------------------------------
class GotoTask(FlightTask):
    """Fly the shaped setpoint to a target point and hold there (Hold, reposition, the
    legs of RTL and missions). yaw NaN: keep the heading. A takeoff (v_z set: the climb
    rate [m/s] below MPC_LAND_ALT1, and done_when_reached) reports "done" once the
    setpoint and the vehicle are at the target height."""

    def __init__(self, x, y, z, yaw=NAN, v_z=None, done_when_reached: bool = False) -> None:
        super().__init__()
        self.tx, self.ty, self.tz, self.tyaw = x, y, z, yaw
        self.v_z = v_z
        self.done_when_reached = done_when_reached
        self.taking_off = done_when_reached

    def activate(self, ctx, prev) -> tuple[TaskEvent, ...]:
        super().activate(ctx, prev)
        if math.isnan(self.tyaw):
            self.tyaw = prev.yaw
        return NO_EVENTS

    def reached(self, st, rad_xy: float, rad_z: float) -> bool:
        x, y, z = st.pos_ned
        return math.hypot(x - self.tx, y - self.ty) <= rad_xy and abs(z - self.tz) <= rad_z

    def update(self, ctx) -> tuple[TaskEvent, ...]:
        L, s, st, dt = ctx.lim, self.traj, ctx.st, ctx.dt
        s.step_xy(self.tx, self.ty, ctx.speed, L.acc_hor, dt)
        v_up = L.v_up
        if self.v_z is not None and -st.pos_ned[2] < L.land_alt1:
            v_up = self.v_z    # PX4: takeoffs climb at MPC_TKO_SPEED below MPC_LAND_ALT1
        s.step_z(self.tz, v_up, L.v_dn, L.acc_up, L.acc_dn, dt)
        s.step_yaw(self.tyaw, L.yawrate_auto, dt)
        self.sp.trajectory(s.x, s.y, s.z, s.vx, s.vy, s.vz, s.ax, s.ay, s.az, s.yaw, s.yawspeed)
        if self.done_when_reached and not ctx.landed and abs(s.z - self.tz) < 1e-3 and \
                self.reached(st, 1e9, L.alt_rad):
            return (TaskEvent("done", target=(self.tx, self.ty, self.tz, self.tyaw)),)
        return NO_EVENTS


class LandTask(FlightTask):
    """Hold the horizontal position, descend at MPC_Z_V_AUTO_DN above MPC_LAND_ALT1,
    MPC_LAND_SPEED below MPC_LAND_ALT2 (linear in between) until the land detector says
    landed."""

    def __init__(self, x=NAN, y=NAN) -> None:
        super().__init__()
        self.tx, self.ty = x, y
        self.tyaw = NAN

    def activate(self, ctx, prev) -> tuple[TaskEvent, ...]:
        super().activate(ctx, prev)
        if math.isnan(self.tx):
            self.tx, self.ty, _ = stopping_point(ctx.lim, ctx.st)
        self.tyaw = prev.yaw
        return NO_EVENTS

    @staticmethod
    def descent_speed(L: Limits, h: float) -> float:
        """Descent rate [m/s] at height h [m] above home."""
        if h >= L.land_alt1:
            return L.v_dn
        if h <= L.land_alt2 or L.land_alt1 <= L.land_alt2:
            return L.land_speed
        f = (h - L.land_alt2) / (L.land_alt1 - L.land_alt2)
        return L.land_speed + f * (L.v_dn - L.land_speed)

    def update(self, ctx) -> tuple[TaskEvent, ...]:
        L, s, st, dt = ctx.lim, self.traj, ctx.st, ctx.dt
        s.step_xy(self.tx, self.ty, ctx.speed, L.acc_hor, dt)
        s.step_vz(self.descent_speed(L, -st.pos_ned[2]), L.acc_up, L.acc_dn, dt)
        s.z = st.pos_ned[2]          # velocity-controlled: the point follows the vehicle
        s.step_yaw(self.tyaw, L.yawrate_auto, dt)
        sp = self.sp
        sp.trajectory(s.x, s.y, NAN, s.vx, s.vy, s.vz, s.ax, s.ay, s.az, s.yaw, 0.0)
        sp.landing = True
        return NO_EVENTS


def return_height(ctx: TaskContext, st, dest=None) -> float:
    """PX4's return altitude above home [m]: RTL_RETURN_ALT, lowered inside RTL_MIN_DIST to
    the cone RTL_CONE_ANG over the destination ``dest`` (n, e, d) [m] (None: home), at
    least 2 NAV_ACC_RAD away from it (2 x the distance inside NAV_ACC_RAD); never below
    the current height."""
    p = ctx.params
    hn, he, _ = ctx.home_ned if dest is None else dest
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


def closest_safe_point(ctx: TaskContext, st) -> tuple[float, float, float]:
    """PX4's RTL_TYPE 0 destination: home or the rally point (n, e, d) [m] horizontally
    closest to the vehicle."""
    n, e, _ = st.pos_ned
    return min((ctx.home_ned, *ctx.rally_ned), key=lambda p: math.hypot(p[0] - n, p[1] - e))


class RtlTask(LegTask):
    """PX4 RTL: climb to RTL_RETURN_ALT (if lower), return over the closest safe point
    (home or a rally point, chosen at activation), descend to RTL_DESCEND_ALT, wait
    RTL_LAND_DELAY, land there. Each phase is a leg (a Goto or Land task). The ground is
    flat: heights are above home wherever the vehicle lands."""

    def __init__(self) -> None:
        super().__init__()
        self.phase = "climb"
        self.t_wait = 0.0
        self.h_return = NAN
        self.dest = (0.0, 0.0, 0.0)      # [m] where it returns to

    return_height = staticmethod(return_height)

    def activate(self, ctx, prev) -> tuple[TaskEvent, ...]:
        super().activate(ctx, prev)
        st = ctx.st
        x, y, z = stopping_point(ctx.lim, st)
        self.dest = closest_safe_point(ctx, st)
        self.h_return = return_height(ctx, st, self.dest)
        self._to(ctx, GotoTask(x, y, -self.h_return))
        self.phase = "climb"
        return NO_EVENTS

    def update(self, ctx) -> tuple[TaskEvent, ...]:
        L, st = ctx.lim, ctx.st
        hn, he, _ = self.dest
        if self.phase == "climb" and self.leg.reached(st, 1e9, L.alt_rad):
            self.phase = "return"
            dn, de = hn - st.pos_ned[0], he - st.pos_ned[1]
            yaw = math.atan2(de, dn) if math.hypot(dn, de) > 2.0 else self.traj.yaw
            self._to(ctx, GotoTask(hn, he, -self.h_return, yaw))
        elif self.phase == "return" and self.leg.reached(st, 1.0, L.alt_rad):
            self.phase = "descend"
            h = min(self.h_return, ctx.params["RTL_DESCEND_ALT"])
            self._to(ctx, GotoTask(hn, he, -h, self.traj.yaw))
            self.t_wait = 0.0
        elif self.phase == "descend" and self.leg.reached(st, 1.0, L.alt_rad):
            delay = ctx.params["RTL_LAND_DELAY"]
            self.t_wait += ctx.dt
            if delay >= 0.0 and self.t_wait >= delay:
                self.phase = "land"
                self._to(ctx, LandTask(hn, he))
        return self.leg.update(ctx)


# --- manual ---------------------------------------------------------------------------
class ManualTask(FlightTask):
    """STABILIZED / MANUAL (tilt from sticks, throttle -> thrust), ALTCTL (tilt from sticks,
    throttle -> climb rate, altitude held when centred), POSCTL (sticks -> horizontal
    velocity in the heading frame, position held when centred). Yaw stick -> yaw rate."""

    reports_landing = False

    def __init__(self, kind: str) -> None:
        super().__init__()
        self.kind = kind         # "stab", "alt", "pos"
        self.hold_xy = None

    def activate(self, ctx, prev) -> tuple[TaskEvent, ...]:
        super().activate(ctx, prev)
        x, y, z = ctx.st.pos_ned
        self.traj.reset(x, y, z, *ctx.st.v_ned, yaw=prev.yaw)
        self.hold_xy = None
        return NO_EVENTS

    def update(self, ctx) -> tuple[TaskEvent, ...]:
        L, s, k, sp, st, dt = ctx.lim, self.traj, ctx.sticks, self.sp, ctx.st, ctx.dt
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
            return NO_EVENTS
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
            return NO_EVENTS
        xs, ys = expo(k.pitch, L.expo_xy, L.dz), expo(k.roll, L.expo_xy, L.dz)
        cy, sy = math.cos(s.yaw), math.sin(s.yaw)
        if xs == 0.0 and ys == 0.0:
            if self.hold_xy is None:
                self.hold_xy = stopping_point(L, st)[:2]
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
        return NO_EVENTS


def _finite3(t):
    """A 3-vector with non-finite entries as NaN (uncontrolled); None -> all NaN."""
    if t is None:
        return (NAN, NAN, NAN)
    return tuple(x if math.isfinite(x) else NAN for x in t)


class OffboardTask(FlightTask):
    """Pass the latest OffboardSetpoint through (PX4 feeds offboard setpoints to the
    controllers unshaped); its trajectory state only tracks the vehicle, so the next task
    starts from the vehicle's state (keeps_trajectory False)."""
    keeps_trajectory = False
    reports_landing = False

    def update(self, ctx) -> tuple[TaskEvent, ...]:
        o, sp, s, st = ctx.offboard, self.sp, self.traj, ctx.st
        sp.landing = False
        if o.q_frd_ned is not None or o.body_rates_frd is not None:
            t = o.thrust if o.thrust is not None and math.isfinite(o.thrust) else 0.5
            thrust = min(max(t, 0.0), 1.0) * 4.0 * ctx.lim.f_max      # [0, 1] of 4 f_max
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
            # no climb-rate control: as in PX4, low thrust and no motion alone mean landed
            sp.landing = True
            return NO_EVENTS
        p = _finite3(o.position_ned)
        v = limit_velocity(_finite3(o.velocity_ned), ctx.lim)
        a = limit_accel(_finite3(o.accel_ned), st.v_ned, ctx.lim)
        if all(math.isnan(x) for x in p + v + a):   # nothing usable: hold where it is
            p = st.pos_ned
        yr = o.yaw_rate if o.yaw_rate is not None and math.isfinite(o.yaw_rate) else 0.0
        if o.yaw is not None and math.isfinite(o.yaw):
            s.yaw = wrap_pi(o.yaw)
        else:
            s.yaw = wrap_pi(s.yaw + yr * ctx.dt)
        if p[2] >= -GROUND_SP_D and math.isnan(v[2]):
            # A position on (or below) the ground: PX4's land detector needs low thrust,
            # which a real vehicle gets pressing on the ground; this noise-free one would
            # creep down at hover thrust for ever. So it is flown down as Land flies it
            # (a descent rate, the commanded descent the detector looks for).
            p = (p[0], p[1], NAN)
            v = (v[0], v[1], LandTask.descent_speed(ctx.lim, -st.pos_ned[2]))
            sp.landing = True
        sp.trajectory(*p, *v, *a, s.yaw, yr)
        s.x, s.y, s.z = st.pos_ned
        return NO_EVENTS
