"""The multicopter cascade, multi-rate: position/velocity (outer, e.g. 50 Hz) ->
attitude (e.g. 250 Hz) -> body rates and allocation (every physics step).

`Controller.update(state, sp, outer)` is called once per physics tick with the ground
truth `VehicleState` (NED/FRD) and the commander's `Setpoint`; it returns the four motor
thrust commands [N]. Plain floats; no allocation beyond small tuples on the hot path.
"""
from __future__ import annotations

import math

from sitl.control import ftc, setpoint as spk
from sitl.control.allocation import SAT_YAW_NEG, SAT_YAW_POS, Allocator
from sitl.control.attitude import AttitudeController, thrust_to_attitude, yaw_of
from sitl.control.position import PositionController
from sitl.control.rate import RateController

_YAW_LOST_T = 1.0     # [s] yaw saturated with a motor at f_max this long: authority lost
_YAW_BACK_T = 1.0     # [s] unsaturated this long: regained


class Controller:
    """Cascade + allocation for one vehicle. ``dt`` is the physics step [s];
    ``att_div``: physics steps per attitude update; ``outer`` calls come from the caller
    at the position-loop rate (dt_outer [s])."""

    def __init__(self, model, mixer, params, dt: float, dt_outer: float, att_div: int,
                 rate_div: int = 1) -> None:
        self.dt, self.dt_outer = dt, dt_outer
        self.att_div, self.rate_div = att_div, rate_div
        self._dt_rate = dt * rate_div     # [s] rate-loop period
        self.m, self.g, self.f_max = model.m, model.g, model.f_max
        self.alloc = Allocator(mixer, model.f_max, model.l, model.d)
        self.rate = RateController()
        self.att = AttitudeController()
        self.pos = PositionController(model.m, model.g, 4.0 * model.f_max,
                                      getattr(model.af, "k_t", 0.0) if hasattr(model, "af") else 0.0)
        self.params = params
        self._ftc, self._plant = None, (model, mixer)   # rotor-loss mode (CTL_FTC_MODE)
        self.configure()
        params.subscribe(self._on_param)
        self._att_cnt = 0
        self._rate_cnt = 0
        # loop outputs held between updates
        self.q_sp = (1.0, 0.0, 0.0, 0.0)
        self.thrust = 0.0                 # [N] collective
        self.rate_sp = (0.0, 0.0, 0.0)    # [rad/s] FRD
        self.torque = (0.0, 0.0, 0.0)     # [N m] FRD
        self.yaw_sp = 0.0
        self._yaw_valid = False
        self.f = (0.0, 0.0, 0.0, 0.0)
        # yaw-authority monitor
        self.yaw_lost_motor = 0           # 0 none, else the motor pinned at f_max
        self._yaw_bad_t = 0.0
        self._yaw_good_t = 0.0
        self._last_kind = spk.OFF

    # --- parameters ---------------------------------------------------------------------
    @property
    def ftc_engaged_motor(self) -> int:
        """0, or the motor (1..4) the rotor-loss mode (CTL_FTC_MODE) is flying without."""
        ftc = self._ftc
        return ftc.engaged.lost if ftc is not None and ftc.engaged is not None else 0

    def configure(self) -> None:
        p = self.params
        self.rate.configure(p)
        self.att.configure(p)
        self.pos.configure(p)
        self.thr_min = p["MPC_THR_MIN"] * 4.0 * self.f_max
        ftc.configure(self, p)

    def _on_param(self, name: str, value) -> None:
        if name.startswith(("MC_", "MPC_", "CTL_")):
            self.configure()

    def reset(self) -> None:
        """Clear all integrators (on the ground / at arming)."""
        self.rate.reset()
        self.pos.reset()

    # --- the tick -----------------------------------------------------------------------
    def update(self, st, sp, outer: bool):
        """One physics step. st: VehicleState (NED/FRD); sp: Setpoint; outer: True on the
        steps where the position loop runs. Returns (f1, f2, f3, f4) [N]."""
        kind = sp.kind
        if kind != self._last_kind:
            if self._last_kind <= spk.IDLE:
                self.reset()
                self._att_cnt = 0
            self._last_kind = kind
        if kind == spk.OFF:
            self.f = (0.0, 0.0, 0.0, 0.0)
            self._yaw_valid = False
            return self.f
        if kind == spk.IDLE:
            self.reset()
            self._yaw_valid = False
            self.f = self.alloc.allocate(self.thr_min, 0.0, 0.0, 0.0)
            return self.f
        qw, qx, qy, qz = st.q_frd_ned
        if not self._yaw_valid:
            self.yaw_sp = yaw_of(qw, qx, qy, qz)
            self._yaw_valid = True
        if outer:
            if kind == spk.TRAJECTORY:
                x, y, z = st.pos_ned
                vx, vy, vz = st.v_ned
                r33 = 1.0 - 2.0 * (qx * qx + qy * qy)
                tn, te, td = self.pos.update(x, y, z, vx, vy, vz, sp, r33, self.dt_outer,
                                             sp.in_air)
                if not (math.isfinite(tn) and math.isfinite(te) and math.isfinite(td)):
                    tn, te, td = 0.0, 0.0, -self.m * self.g   # never pass NaN downstream
                    self.pos.reset()
                if math.isfinite(sp.yaw):
                    self.yaw_sp = sp.yaw
                w, a, b, c, n = thrust_to_attitude(tn, te, td, self.yaw_sp)
                self.q_sp = (w, a, b, c)
                self.thrust = n
            elif kind == spk.ATTITUDE:
                self.q_sp = (sp.qw, sp.qx, sp.qy, sp.qz)
                self.thrust = sp.thrust
            else:
                self.thrust = sp.thrust
            self._monitor_yaw()
        self._att_cnt -= 1
        if self._att_cnt <= 0:
            self._att_cnt = self.att_div
            if kind == spk.RATES:
                self.rate_sp = (sp.p, sp.q, sp.r)
            else:
                dw, dx, dy, dz = self.q_sp
                self.rate_sp = self.att.update(qw, qx, qy, qz, dw, dx, dy, dz, sp.yawspeed)
        self._rate_cnt -= 1
        if self._rate_cnt > 0:
            return self.f
        self._rate_cnt = self.rate_div
        p0, p1, p2 = self.rate_sp
        w0, w1, w2 = st.omega_frd
        a = self.alloc
        u0, u1, u2 = self.rate.update(p0, p1, p2, w0, w1, w2, self._dt_rate, a.sat,
                                      sp.in_air)
        u0 = 1.0 if u0 > 1.0 else (-1.0 if u0 < -1.0 else u0)
        u1 = 1.0 if u1 > 1.0 else (-1.0 if u1 < -1.0 else u1)
        u2 = 1.0 if u2 > 1.0 else (-1.0 if u2 < -1.0 else u2)
        self.f = a.allocate(self.thrust, u0 * a.tau_max_roll, u1 * a.tau_max_pitch,
                            u2 * a.tau_max_yaw)
        return self.f

    def _monitor_yaw(self) -> None:
        """Yaw authority lost: yaw demand cut by saturation while a motor is pinned at
        f_max, for _YAW_LOST_T (MODEL.md item 10: lambda_i below 1/(thrust-to-weight))."""
        a = self.alloc
        f = a.f
        top = max(f)
        if a.sat & (SAT_YAW_POS | SAT_YAW_NEG) and a.yaw_scale < 0.5 and top >= 0.999 * self.f_max:
            self._yaw_good_t = 0.0
            self._yaw_bad_t += self.dt_outer
            if self._yaw_bad_t >= _YAW_LOST_T and not self.yaw_lost_motor:
                self.yaw_lost_motor = f.index(top) + 1
        else:
            self._yaw_bad_t = 0.0
            if self.yaw_lost_motor:
                self._yaw_good_t += self.dt_outer
                if self._yaw_good_t >= _YAW_BACK_T:
                    self.yaw_lost_motor = 0
