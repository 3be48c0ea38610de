"""PX4's Follow Me (AUTO.FOLLOW_TARGET, FlightTaskAutoFollowTarget with its
TargetEstimator): the target's position from FOLLOW_TARGET messages, and the task that
keeps the vehicle FLW_TGT_DST from it at the angle FLW_TGT_FA from its course, FLW_TGT_HT
above home (or above the target with FLW_TGT_ALT_M = 2), facing it.

`TargetTrack` (owned by the commander, fed by the link) is an alpha-beta tracker in local
NED: each measurement, dt after the last, corrects the predicted position by alpha and the
velocity by beta / dt, with alpha = 1 - exp(-2 dt / tau), beta = alpha^2 / (2 - alpha)
(critically damped, stable at any message rate) and the time constant tau = 0.2 s +
5 s * FLW_TGT_RS (lower: more responsive, as PX4's responsiveness); a measured velocity
(est_capabilities bit VEL) is blended in by alpha instead. Between
measurements the target is extrapolated at its estimated velocity. No measurement for
LOST_S of sim time (and, when the link gives wall times, LOST_WALL_S of wall time): the
target is lost and the task holds where it stops, as PX4 does.

Local NED [m]; angles [rad] except FLW_TGT_FA [deg] (0 in front of the target, + clockwise).
"""
from __future__ import annotations

import math

from sitl.control.flight_task import NO_EVENTS, FlightTask, TaskEvent, stopping_point

LOST_S = 3.0            # [s sim] no FOLLOW_TARGET for this long: target lost
LOST_WALL_S = 2.5       # [s wall] and this long in wall time (MAVSDK sends at 1 Hz wall)
MIN_COURSE_SPEED = 0.5  # [m/s] below this the target's course is not updated
COURSE_TAU = 1.0        # [s] time constant of the course (offset direction) filter
CHASE_DIST = 3.0        # [m] farther than this from the follow point: shaped chase first
EST_VEL = 2             # est_capabilities bit 1: the message carries a velocity
TAU_MIN, TAU_PER_RS = 0.2, 5.0   # [s] the tracker's time constant at FLW_TGT_RS 0, per unit


class TargetTrack:
    """The followed target's estimate (local NED). ``t_us`` of the last measurement
    (-1: none)."""

    def __init__(self) -> None:
        self.t_us = -1
        self.n = self.e = self.d = 0.0
        self.vn = self.ve = self.vd = 0.0
        self.wall_s: float | None = None     # [s] wall arrival of the last measurement
        self.wall_now: float | None = None   # [s] latest wall time the link reported

    def reset(self) -> None:
        self.t_us = -1

    def measure(self, t_us: int, ned, vel_ned, rs: float, wall_s: float | None = None) -> None:
        """A target position ned [m] at sim time t_us [us]; vel_ned [m/s] or None;
        rs = FLW_TGT_RS in [0, 1] (0: trust each measurement fully)."""
        n, e, d = ned
        dt = (t_us - self.t_us) * 1e-6
        if self.t_us < 0 or dt > 10.0 * LOST_S:
            self.n, self.e, self.d = n, e, d
            self.vn, self.ve, self.vd = vel_ned if vel_ned is not None else (0.0, 0.0, 0.0)
        elif dt > 1e-4:
            tau = TAU_MIN + TAU_PER_RS * min(max(rs, 0.0), 1.0)
            alpha = 1.0 - math.exp(-2.0 * dt / tau)
            beta = alpha * alpha / (2.0 - alpha)
            pn, pe, pd = self.n + self.vn * dt, self.e + self.ve * dt, self.d + self.vd * dt
            rn, re, rd = n - pn, e - pe, d - pd
            self.n, self.e, self.d = pn + alpha * rn, pe + alpha * re, pd + alpha * rd
            if vel_ned is not None:
                self.vn += alpha * (vel_ned[0] - self.vn)
                self.ve += alpha * (vel_ned[1] - self.ve)
                self.vd += alpha * (vel_ned[2] - self.vd)
            else:
                k = beta / dt
                self.vn += k * rn
                self.ve += k * re
                self.vd += k * rd
        else:   # a repeat at the same instant: take the newer position
            self.n, self.e, self.d = n, e, d
        self.t_us = t_us
        if wall_s is not None:
            self.wall_s = self.wall_now = wall_s

    def lost(self, t_us: int) -> bool:
        if self.t_us < 0:
            return True
        if (t_us - self.t_us) * 1e-6 <= LOST_S:
            return False
        w, now = self.wall_s, self.wall_now
        return w is None or now is None or now - w > LOST_WALL_S

    def predict(self, t_us: int):
        """(n, e, d, vn, ve, vd) extrapolated to t_us, or None when lost."""
        if self.lost(t_us):
            return None
        dt = (t_us - self.t_us) * 1e-6
        return (self.n + self.vn * dt, self.e + self.ve * dt, self.d + self.vd * dt,
                self.vn, self.ve, self.vd)


class FollowTask(FlightTask):
    """AUTO.FOLLOW_TARGET: reads the commander's `TargetTrack` (never writes it)."""
    reports_landing = False

    def __init__(self, track: TargetTrack) -> None:
        super().__init__()
        self.track = track
        self.un, self.ue = 1.0, 0.0     # the target's course (unit, filtered)
        self.hold: tuple[float, float] | None = None

    def activate(self, ctx, prev) -> tuple[TaskEvent, ...]:
        super().activate(ctx, prev)
        # until the target moves: as if it were heading away from the vehicle
        est = self.track.predict(ctx.st.t_us)
        n, e, _ = ctx.st.pos_ned
        if est is not None and math.hypot(est[0] - n, est[1] - e) > 0.5:
            k = math.hypot(est[0] - n, est[1] - e)
            self.un, self.ue = (est[0] - n) / k, (est[1] - e) / k
        else:
            self.un, self.ue = math.cos(prev.yaw), math.sin(prev.yaw)
        self.hold = None
        return NO_EVENTS

    def update(self, ctx) -> tuple[TaskEvent, ...]:
        L, s, st, dt, p = ctx.lim, self.traj, ctx.st, ctx.dt, ctx.params
        est = self.track.predict(st.t_us)
        h = p["FLW_TGT_HT"]
        z_home = ctx.home_ned[2]
        if est is None:         # lost (or never seen): hold where the vehicle stops
            if self.hold is None:
                self.hold = stopping_point(L, st)[:2]
            s.step_xy(self.hold[0], self.hold[1], ctx.speed, L.acc_hor, dt)
            s.step_z(s.z, L.v_up, L.v_dn, L.acc_up, L.acc_dn, dt)
            s.step_yaw(s.yaw, L.yawrate_auto, dt)
            self.sp.trajectory(s.x, s.y, s.z, s.vx, s.vy, s.vz, s.ax, s.ay, s.az, s.yaw, 0.0)
            return NO_EVENTS
        self.hold = None
        tn, te, td, vn, ve, vd = est
        self._course(vn, ve, p["FLW_TGT_MAX_VEL"], p["FLW_TGT_DST"], dt)
        a = math.radians(p["FLW_TGT_FA"])
        ca, sa = math.cos(a), math.sin(a)
        on, oe = ca * self.un - sa * self.ue, sa * self.un + ca * self.ue
        dist = p["FLW_TGT_DST"]
        xn, xe = tn + on * dist, te + oe * dist
        tz = td - h if int(p["FLW_TGT_ALT_M"]) == 2 else min(s.z, z_home - h)
        s.step_z(tz, L.v_up, L.v_dn, L.acc_up, L.acc_dn, dt)
        if math.hypot(xn - s.x, xe - s.y) > CHASE_DIST:
            # far from the follow point: a shaped chase at full speed
            s.step_xy(xn, xe, L.xy_vel_max, L.acc_hor, dt)
        else:
            # on it: the point itself, with the target's velocity as feed-forward
            s.ax, s.ay = (vn - s.vx) / dt, (ve - s.vy) / dt
            amax = L.acc_hor
            ah = math.hypot(s.ax, s.ay)
            if ah > amax:
                s.ax, s.ay = s.ax / ah * amax, s.ay / ah * amax
            s.vx, s.vy = s.vx + s.ax * dt, s.vy + s.ay * dt
            s.x, s.y = xn, xe
        n, e, _ = st.pos_ned
        yaw = math.atan2(te - e, tn - n) if math.hypot(te - e, tn - n) > 1.0 else s.yaw
        s.step_yaw(yaw, L.yawrate_auto, dt)
        self.sp.trajectory(s.x, s.y, s.z, s.vx, s.vy, s.vz, s.ax, s.ay, s.az, s.yaw,
                           s.yawspeed)
        return NO_EVENTS

    def _course(self, vn: float, ve: float, v_tan_max: float, dist: float, dt: float) -> None:
        """Low-pass the target's course; the follow point swings round the target at most
        at FLW_TGT_MAX_VEL [m/s] tangential."""
        v = math.hypot(vn, ve)
        if v < MIN_COURSE_SPEED:
            return
        wn, we = vn / v, ve / v
        ang = math.atan2(self.un * we - self.ue * wn, self.un * wn + self.ue * we)
        step = ang * min(1.0, dt / COURSE_TAU)
        lim = (v_tan_max / max(dist, 0.1)) * dt
        step = max(-lim, min(lim, step))
        c, sn = math.cos(step), math.sin(step)
        self.un, self.ue = c * self.un - sn * self.ue, sn * self.un + c * self.ue
