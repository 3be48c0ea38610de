"""The multicopter cascade, multi-rate: position/velocity (outer, e.g. 50 Hz) ->
attitude (e.g. 250 Hz) -> body rates and allocation (every physics step).

`Controller.update(state, sp, outer)` is called once per physics tick with the ground
truth `VehicleState` (NED/FRD) and the commander's `Setpoint`; it returns the four motor
thrust commands [N]. Plain floats; no allocation beyond small tuples on the hot path.
"""
from __future__ import annotations

import math

from sitl.control.adaptive import AdaptiveGains
from sitl.control.alloc_lam import LamAllocator
from sitl.control.allocation import SAT_YAW_NEG, SAT_YAW_POS, Allocator
from sitl.control.attitude import AttitudeController, AttitudeGains, thrust_to_attitude, yaw_of
from sitl.control.ftc import RotorLossFTC
from sitl.control.position import PositionController, PositionGains
from sitl.control.rate import RateController, RateGains
from sitl.control.setpoint import ATTITUDE, IDLE, OFF, RATES, TRAJECTORY
from sitl.model.airframe import Airframe
from sitl.model.mixer import Mixer
from sitl.params import ParamStore

_YAW_LOST_T = 1.0     # [s] yaw saturated with a motor at f_max this long: authority lost
_YAW_BACK_T = 1.0     # [s] unsaturated this long: regained
_RATE_AXES = ("ROLL", "PITCH", "YAW")     # FRD x, y, z in parameter names


# --- parameters -> gain records (the only place the control parts meet parameter names) --
def rate_gains(p) -> RateGains:
    """MC_*RATE_* and MC_*_INT_LIM of a ParamStore-like mapping -> `RateGains`."""
    def scaled(term: str) -> tuple:      # PX4: MC_*RATE_K multiplies P, I and D
        return tuple(p[f"MC_{ax}RATE_K"] * p[f"MC_{ax}RATE_{term}"] for ax in _RATE_AXES)
    return RateGains(kp=scaled("P"), ki=scaled("I"), kd=scaled("D"),
                     kff=tuple(p[f"MC_{ax}RATE_FF"] for ax in _RATE_AXES),
                     ilim=tuple(p[f"MC_{s}_INT_LIM"] for s in ("RR", "PR", "YR")))


def attitude_gains(p) -> AttitudeGains:
    """MC_{ROLL,PITCH,YAW}_P and MC_*RATE_MAX [deg/s] -> `AttitudeGains` (rad/s)."""
    return AttitudeGains(
        kp=(p["MC_ROLL_P"], p["MC_PITCH_P"], p["MC_YAW_P"]),
        rate_max=(math.radians(p["MC_ROLLRATE_MAX"]), math.radians(p["MC_PITCHRATE_MAX"]),
                  math.radians(p["MC_YAWRATE_MAX"])))


def position_gains(p) -> PositionGains:
    """MPC_* position/velocity gains and limits, CTL_ALT_MODE -> `PositionGains`."""
    return PositionGains(
        kp_xy=p["MPC_XY_P"], kp_z=p["MPC_Z_P"],
        kv_xy=(p["MPC_XY_VEL_P_ACC"], p["MPC_XY_VEL_I_ACC"], p["MPC_XY_VEL_D_ACC"]),
        kv_z=(p["MPC_Z_VEL_P_ACC"], p["MPC_Z_VEL_I_ACC"], p["MPC_Z_VEL_D_ACC"]),
        vmax_xy=p["MPC_XY_VEL_MAX"], vmax_up=p["MPC_Z_VEL_MAX_UP"],
        vmax_dn=p["MPC_Z_VEL_MAX_DN"], tilt_max=math.radians(p["MPC_TILTMAX_AIR"]),
        thr_min=p["MPC_THR_MIN"], thr_max=p["MPC_THR_MAX"],
        thr_xy_margin=p["MPC_THR_XY_MARG"], adaptive=p["CTL_ALT_MODE"] == 1)


def adaptive_gains(p) -> AdaptiveGains:
    """CTL_ALT_* -> `AdaptiveGains`."""
    return AdaptiveGains(c1=p["CTL_ALT_C1"], c2=p["CTL_ALT_C2"], rho=p["CTL_ALT_RHO"],
                         theta_min=p["CTL_ALT_TH_MIN"], theta_max=p["CTL_ALT_TH_MAX"])


class _NoDiagnosis:
    """Stands in for `sitl.control.diagnosis.Diagnosis` until `use_diagnosis`."""
    enabled, est, alloc = False, None, None

    def tick(self, f_cmd, in_air) -> None:
        pass


_NO_DIAGNOSIS = _NoDiagnosis()


class Controller:
    """Cascade + allocation for one vehicle.

    af: the plant description (`Airframe`: m, g, l, d, k_t, f_max, inertia, rotor lag);
    mixer: its `Mixer`; params: the vehicle's ParamStore (read here only, on change);
    dt: physics step [s]; dt_outer: position-loop period [s] (the caller passes
    ``outer=True`` at that rate); att_div, rate_div: physics steps per attitude and per
    rate-loop update."""

    def __init__(self, af: Airframe, mixer: Mixer, params: ParamStore, dt: float,
                 dt_outer: float, att_div: int, rate_div: int) -> None:
        self.af, self.mixer = af, mixer
        self.dt, self.dt_outer = dt, dt_outer
        self.att_div, self.rate_div = att_div, rate_div
        self.dt_rate = dt * rate_div      # [s] rate-loop period
        self.alloc = self._alloc_healthy = Allocator(mixer, af.f_max, af.l, af.d)
        # the motor diagnosis (`use_diagnosis`): its estimator runs at the start of each
        # tick on the previous step's command; CTL_FTC_MODE 3 allocates with its lam_hat
        self.diag = _NO_DIAGNOSIS
        self.rate = RateController(rate_gains(params))
        self.att = AttitudeController(attitude_gains(params))
        self.pos = PositionController(af.m, af.g, 4.0 * af.f_max, af.k_t,
                                      position_gains(params), adaptive_gains(params))
        # rotor-loss mode (CTL_FTC_MODE 1, 2): the RotorLossFTC the tick consults, or None;
        # built once (its design takes a while) and kept while the mode is off
        self.ftc: RotorLossFTC | None = None
        self._ftc_built: RotorLossFTC | None = None
        self.params = params
        self.configure()
        params.subscribe(self._on_param)
        self._att_cnt = 0
        self._rate_cnt = 0
        # loop outputs held between updates
        self.q_sp = (1.0, 0.0, 0.0, 0.0)
        self.thrust = 0.0                 # [N] collective
        self.rate_sp = (0.0, 0.0, 0.0)    # [rad/s] FRD
        self.yaw_sp = 0.0
        self._yaw_valid = False
        self.f = (0.0, 0.0, 0.0, 0.0)
        # yaw-authority monitor
        self.yaw_lost_motor = 0           # 0 none, else the motor pinned at f_max
        self._yaw_bad_t = 0.0
        self._yaw_good_t = 0.0
        self._last_kind = OFF

    # --- parameters ---------------------------------------------------------------------
    @property
    def ftc_engaged_motor(self) -> int:
        """0, or the motor (1..4) the rotor-loss mode (CTL_FTC_MODE) is flying without."""
        ftc = self.ftc
        return ftc.engaged.lost if ftc is not None and ftc.engaged is not None else 0

    def configure(self) -> None:
        """Read every gain, limit and mode from the parameters into the parts' setters."""
        p = self.params
        self.rate.set_gains(rate_gains(p))
        self.att.set_gains(attitude_gains(p))
        self.pos.set_gains(position_gains(p), adaptive_gains(p))
        self.thr_min = p["MPC_THR_MIN"] * 4.0 * self.af.f_max     # [N] armed ground idle
        mode = p["CTL_FTC_MODE"]
        lam_alloc = self.diag.alloc if mode == 3 and self.diag.enabled else None
        self.alloc = lam_alloc or self._alloc_healthy
        if mode in (1, 2) or lam_alloc is not None:
            if self._ftc_built is None:
                self._ftc_built = RotorLossFTC(self.af, self.mixer, self.dt, self.dt_rate,
                                               self.dt_outer, mode)
            self._ftc_built.set_mode(mode, self.diag.est)
            self.ftc = self._ftc_built
        elif self.ftc is not None:
            self.ftc.disengage()
            self.ftc = None

    # --- issue 14: allocation with the estimated effectiveness (CTL_FTC_MODE 3) ---
    def use_diagnosis(self, diag) -> None:
        """diag: the vehicle's `sitl.control.diagnosis.Diagnosis`; CTL_FTC_MODE 3
        allocates with its lam_hat and flies the rotor-loss law on its verdict."""
        af = self.af
        self.diag = diag
        diag.alloc = LamAllocator(self.mixer, af.f_max, af.l, af.d, diag.est)
        diag._notify = self.configure     # FD_EST_EN switches mode 3's allocation
        self.configure()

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
        self.diag.tick(self.f, sp.in_air)     # what the last step did, seen by the IMU now
        if self.ftc is not None and self._ftc_tick(st, sp, outer):
            return self.f
        kind = sp.kind
        if kind != self._last_kind:
            if self._last_kind <= IDLE:
                self.reset()
                self._att_cnt = 0
            self._last_kind = kind
        if kind == OFF:
            self.f = (0.0, 0.0, 0.0, 0.0)
            self._yaw_valid = False
            return self.f
        if kind == IDLE:
            self.reset()
            self._yaw_valid = False
            self.f = self.alloc.allocate(self.thr_min, 0.0, 0.0, 0.0)
            return self.f
        qw, qx, qy, qz = st.q_frd_ned
        if not self._yaw_valid:
            self.yaw_sp = yaw_of(qw, qx, qy, qz)
            self._yaw_valid = True
        if outer:
            if kind == TRAJECTORY:
                x, y, z = st.pos_ned
                vx, vy, vz = st.v_ned
                r33 = 1.0 - 2.0 * (qx * qx + qy * qy)
                tn, te, td = self.pos.update(x, y, z, vx, vy, vz, sp, r33, self.dt_outer,
                                             sp.in_air)
                if not (math.isfinite(tn) and math.isfinite(te) and math.isfinite(td)):
                    tn, te, td = 0.0, 0.0, -self.af.m * self.af.g   # never pass NaN downstream
                    self.pos.reset()
                if math.isfinite(sp.yaw):
                    self.yaw_sp = sp.yaw
                w, a, b, c, n = thrust_to_attitude(tn, te, td, self.yaw_sp)
                self.q_sp = (w, a, b, c)
                self.thrust = n
            elif kind == ATTITUDE:
                self.q_sp = (sp.qw, sp.qx, sp.qy, sp.qz)
                self.thrust = sp.thrust
            else:
                self.thrust = sp.thrust
            self._monitor_yaw()
        self._att_cnt -= 1
        if self._att_cnt <= 0:
            self._att_cnt = self.att_div
            if kind == RATES:   # limited by MC_*RATE_MAX, as PX4's rate controller does
                m0, m1, m2 = self.att.rate_max
                self.rate_sp = (max(-m0, min(m0, sp.p)), max(-m1, min(m1, sp.q)),
                                max(-m2, min(m2, sp.r)))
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
        u0, u1, u2 = self.rate.update(p0, p1, p2, w0, w1, w2, self.dt_rate, a.sat,
                                      sp.in_air)
        u0 = 1.0 if u0 > 1.0 else (-1.0 if u0 < -1.0 else u0)
        u1 = 1.0 if u1 > 1.0 else (-1.0 if u1 < -1.0 else u1)
        u2 = 1.0 if u2 > 1.0 else (-1.0 if u2 < -1.0 else u2)
        self.f = a.allocate(self.thrust, u0 * a.tau_max_roll, u1 * a.tau_max_pitch,
                            u2 * a.tau_max_yaw)
        return self.f

    def _ftc_tick(self, st, sp, outer: bool) -> bool:
        """The rotor-loss mode's part of the tick (CTL_FTC_MODE 1, 2): True when it flew
        this step (self.f, self.thrust set), False to let the cascade fly it."""
        ftc = self.ftc
        if ftc.engaged is None:
            lost = ftc.detect(st, sp)
            if not lost:
                if outer and ftc.mode == 3:
                    self.alloc.limit_position_loop(self.pos)
                return False
            ftc.engage(lost, st)
            outer = True
        elif sp.kind <= IDLE:
            ftc.disengage()
            self._last_kind = OFF     # the cascade resets its integrators
            return False
        if outer:
            ftc.outer(st, sp)
        self._rate_cnt -= 1
        if self._rate_cnt > 0:
            return True
        self._rate_cnt = self.rate_div
        self.f, self.thrust = ftc.inner(st)
        return True

    def _monitor_yaw(self) -> None:
        """Yaw authority lost: yaw demand cut by saturation while a motor is pinned at
        f_max, for _YAW_LOST_T (MODEL.md item 10: lambda_i below 1/(thrust-to-weight))."""
        a = self.alloc
        f = a.f
        top = max(f)
        if a.sat & (SAT_YAW_POS | SAT_YAW_NEG) and a.yaw_scale < 0.5 and top >= 0.999 * a.f_max:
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
