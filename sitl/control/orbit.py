"""PX4's Orbit mode (FlightTaskOrbit, MAV_CMD_DO_ORBIT): fly a circle around a centre at
a tangential speed, with one of the ORBIT_YAW_BEHAVIOUR headings.

The task first flies (shaped, at the auto cruise speed) to the nearest point of the
circle and to the orbit altitude, then runs a reference point along the circle, speeding
up at MPC_ACC_HOR to the commanded speed: the setpoint is that point with its velocity and
centripetal acceleration as feed-forward. A new request while orbiting (radius, speed,
centre, yaw behaviour) is taken smoothly: the radius moves at RADIUS_RATE, the speed at
MPC_ACC_HOR. As PX4, the speed is limited so that the centripetal acceleration stays
within MPC_ACC_HOR (and MPC_XY_VEL_MAX).

Local NED [m], yaw [rad]; phi is the reference point's bearing from the centre (atan2 of
east over north), so clockwise seen from above is phi increasing.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from sitl.control.flight_task import NO_EVENTS, FlightTask, TaskEvent
from sitl.control.trajectory import wrap_pi

# ORBIT_YAW_BEHAVIOUR
YAW_TO_CENTRE, YAW_INITIAL, YAW_UNCONTROLLED, YAW_TANGENT, YAW_RC, YAW_UNCHANGED = range(6)
RADIUS_RATE = 1.0      # [m/s] a radius change while orbiting
ON_CIRCLE = 1.0        # [m] radial distance under which the approach is over
DEFAULT_RADIUS = 10.0  # [m] DO_ORBIT with NaN radius and no orbit running
DEFAULT_SPEED = 1.0    # [m/s] PX4's default orbit speed


class OrbitRequest(NamedTuple):
    """An orbit: centre (n, e) [m, local NED], d [m] altitude of the circle (local NED
    down), radius [m] > 0, clockwise (seen from above), speed [m/s] > 0 (tangential),
    yaw_mode (ORBIT_YAW_BEHAVIOUR 0..4)."""
    n: float
    e: float
    d: float
    radius: float
    clockwise: bool
    speed: float
    yaw_mode: int


def max_speed(lim, radius: float) -> float:
    """[m/s] the fastest orbit of ``radius`` [m]: centripetal acceleration within
    MPC_ACC_HOR, and MPC_XY_VEL_MAX."""
    return min(lim.xy_vel_max, math.sqrt(max(radius, 0.0) * lim.acc_hor))


class OrbitTask(FlightTask):
    reports_landing = False

    def __init__(self, req: OrbitRequest) -> None:
        super().__init__()
        self.req = req
        self.approach = True
        self.r = req.radius         # [m] radius flown now (moves towards req.radius)
        self.v = 0.0                # [m/s] signed tangential speed (+ clockwise)
        self.phi = 0.0              # [rad] bearing of the reference point from the centre
        self.yaw0 = 0.0             # [rad] heading at activation (YAW_INITIAL)

    def change(self, req: OrbitRequest) -> None:
        """A new DO_ORBIT while orbiting: taken over smoothly from the next update."""
        moved = math.hypot(req.n - self.req.n, req.e - self.req.e) > 1e-3
        self.req = req
        if moved:                   # a new centre: fly to its circle first
            self.approach = True

    def activate(self, ctx, prev) -> tuple[TaskEvent, ...]:
        super().activate(ctx, prev)
        self.yaw0 = prev.yaw
        self.approach = True
        self.v = 0.0
        return NO_EVENTS

    def update(self, ctx) -> tuple[TaskEvent, ...]:
        L, s, dt, q = ctx.lim, self.traj, ctx.dt, self.req
        s.step_z(q.d, L.v_up, L.v_dn, L.acc_up, L.acc_dn, dt)
        if self.approach:
            self._approach(ctx)
        if not self.approach:
            self._orbit(ctx)
        target = self._yaw_target()
        s.step_yaw(target, L.yawrate_auto, dt)
        if not self.approach and q.yaw_mode in (YAW_TO_CENTRE, YAW_TANGENT) and \
                abs(wrap_pi(target - s.yaw)) < 1e-6:
            s.yawspeed = self.v / self.r      # turning with the orbit: feed it forward
        self.sp.trajectory(s.x, s.y, s.z, s.vx, s.vy, s.vz, s.ax, s.ay, s.az, s.yaw,
                           s.yawspeed)
        return NO_EVENTS

    def _approach(self, ctx) -> None:
        """Fly to the nearest point of the circle; then start orbiting from rest there."""
        s, q = self.traj, self.req
        dn, de = s.x - q.n, s.y - q.e
        dist = math.hypot(dn, de)
        self.phi = math.atan2(de, dn) if dist > 1e-3 else 0.0
        tx = q.n + q.radius * math.cos(self.phi)
        ty = q.e + q.radius * math.sin(self.phi)
        s.step_xy(tx, ty, ctx.speed, ctx.lim.acc_hor, ctx.dt)
        st = ctx.st
        if math.hypot(s.x - tx, s.y - ty) < 1e-3 and \
                abs(math.hypot(st.pos_ned[0] - q.n, st.pos_ned[1] - q.e) - q.radius) < ON_CIRCLE:
            self.approach = False
            self.r = q.radius
            self.v = 0.0

    def _orbit(self, ctx) -> None:
        L, s, dt, q = ctx.lim, self.traj, ctx.dt, self.req
        # radius: towards the requested one at RADIUS_RATE
        dr = q.radius - self.r
        r_dot = max(-RADIUS_RATE, min(RADIUS_RATE, dr / dt))
        self.r += r_dot * dt
        # speed: towards the requested one (signed by direction) within MPC_ACC_HOR
        v_max = max_speed(L, self.r)
        v_want = min(q.speed, v_max) * (1.0 if q.clockwise else -1.0)
        dv = max(-L.acc_hor * dt, min(L.acc_hor * dt, v_want - self.v))
        self.v += dv
        w = self.v / self.r                      # [rad/s] + clockwise
        self.phi = wrap_pi(self.phi + w * dt)
        c, sn = math.cos(self.phi), math.sin(self.phi)
        s.x, s.y = q.n + self.r * c, q.e + self.r * sn
        # velocity: tangential (east of north is +phi) plus the radial change
        s.vx = -self.v * sn + r_dot * c
        s.vy = self.v * c + r_dot * sn
        # acceleration: centripetal plus the tangential speed change
        a_c = self.v * w
        a_t = dv / dt
        s.ax = -a_c * c - a_t * sn
        s.ay = -a_c * sn + a_t * c

    def _yaw_target(self) -> float:
        q, s = self.req, self.traj
        mode = q.yaw_mode
        if mode == YAW_TO_CENTRE:
            return math.atan2(q.e - s.y, q.n - s.x) if math.hypot(q.e - s.y, q.n - s.x) > 0.5 \
                else s.yaw
        if mode == YAW_TANGENT:
            if self.approach or abs(self.v) < 0.1:
                return s.yaw
            return wrap_pi(self.phi + (math.pi / 2 if self.v > 0 else -math.pi / 2))
        if mode == YAW_UNCONTROLLED:
            return s.yaw
        return self.yaw0            # initial heading (and RC: no sticks here)

    def status(self) -> tuple[float, float, float, float]:
        """(radius [m] signed + clockwise, centre n, e, d [m local NED]) of ORBIT_EXECUTION_STATUS."""
        q = self.req
        return (q.radius if q.clockwise else -q.radius), q.n, q.e, q.d
