"""The quadrotor plant: Lambda faults -> rotor model -> RK4 (or the midpoint rule RK2) ->
quaternion renormalise -> kinematic ground clamp. Model frames only (inertial N-W-Up, body
F-L-U); the conversion to NED/FRD is `sitl.model.frames`.

`Quadrotor` integrates the full model (eq. 46); `sitl.model.simplified` the paper's
simplified model (eq. 52, completed) behind the same API; `sitl.model.plant` picks one by
``physics.model``. The hot path is plain floats: one straight-line Runge-Kutta step per
call (RK4, or RK2 with ``physics.integrator: rk2``), generated from the model's equations
(`sitl.model.dynamics`, `sitl.model.rk4`).

Read API (for `sitl.model.frames.LiveState` and other readers that keep a snapshot):
`state_vector()` is the state as an immutable tuple in the order of ``STATE``;
`snapshot()` gives it with the pose where ``FULL_STATE`` has it; `v_nwu_of` and
`specific_force_of` read such a tuple later.
"""
from __future__ import annotations

import math

from sitl.model import rk4
from sitl.model.airframe import Airframe
from sitl.model.dynamics import FULL_STATE, compile_deriv, compile_propulsion, full_equations

_sqrt = math.sqrt


class Quadrotor:
    """One quadrotor, full Newton-Euler model in the Fossen form.

    Ground: the plane z = 0 (N-W-Up, through home). Motor i = 1..4 as in MODEL.md.
    ``integrator``: ``"rk4"`` (the default here: MODEL.md's analytic checks) or ``"rk2"``
    (the midpoint rule, `sitl.model.rk4.METHODS`).
    """

    STATE = FULL_STATE                        # order of `state_vector()`
    equations = staticmethod(full_equations)  # Airframe -> dynamics.Equations

    def __init__(self, af: Airframe | None = None, integrator: str = "rk4"):
        af = af if af is not None else Airframe()
        if integrator not in rk4.METHODS:
            raise ValueError(f"integrator {integrator!r} not in {rk4.INTEGRATORS}")
        self.af = af
        self.integrator = integrator
        self.m = af.m              # [kg]
        self.g = af.g              # [m/s^2]
        self.l = af.l              # [m]
        self.d = af.d              # [m]
        self.f_max = af.f_max      # [N] per motor
        self.rotor_model = af.rotor_model
        self._k_f = af.k_f         # [N s^2/rad^2]
        self._inv_k_f = 1.0 / af.k_f
        self._tau = af.tau_motor   # [s]
        self._weight = af.m * af.g  # [N]
        self.lam = [1.0, 1.0, 1.0, 1.0]       # applied Lambda
        self._lam_next = [1.0, 1.0, 1.0, 1.0]  # set_lambda() target, applied at next step
        self._lam_set = False                  # set_lambda() called since the last step
        self.f_cmd = [0.0, 0.0, 0.0, 0.0]     # [N] after clamp to [0, f_max]
        self.f_actual = [0.0, 0.0, 0.0, 0.0]  # [N]
        self.rotor_speed = [0.0, 0.0, 0.0, 0.0]  # [rad/s] magnitude; spin sign per MODEL.md
        self.on_ground = True
        self.touchdown_speed = 0.0  # [m/s]
        self._td_peak = 0.0  # [m/s] highest touchdown speed since take_touchdown_peak()
        # [m/s] N-W-Up, the wind over the next step (`set_wind`); None: still air, which
        # steps with the still-air equations exactly as without a wind model
        self.wind_nwu: tuple[float, float, float] | None = None
        self._make_derivs()
        self.place(0.0, 0.0, 0.0)

    def _make_derivs(self) -> None:
        eq = self.equations(self.af)
        self._deriv = compile_deriv(eq)        # (*s[_lo:], fz, tx, ty, tz) -> rates
        self._lo = len(eq.state) - len(eq.args)
        self._prop = compile_propulsion(eq)   # (f1..f4) -> (fz, tx, ty, tz)
        # One integrator step in the air (called straight from `step`), with the rotor lag:
        # (s, h, tau, a1..a4, w1..w4, k1..k4) -> (s_new, rotor speeds a1..a4 new);
        # with constant thrusts: (s, h, f1..f4) -> s_new.
        m = self.integrator
        self._step_rotor = rk4.make_step(eq, rotor=True, method=m)
        self._step_direct = rk4.make_step(eq, rotor=False, method=m)
        # the same with the wind inputs (drag on the air-relative velocity): rotor step,
        # direct step, derivative
        eqw = self.equations(self.af, wind=True)
        self._windy = (rk4.make_step(eqw, rotor=True, method=m),
                       rk4.make_step(eqw, rotor=False, method=m), compile_deriv(eqw))

    def set_wind(self, wind_ned) -> None:
        """The wind [m/s] NED over the next steps; None or zero: still air."""
        if wind_ned is None or not any(wind_ned):
            self.wind_nwu = None
        else:
            self.wind_nwu = (float(wind_ned[0]), -float(wind_ned[1]), -float(wind_ned[2]))

    # --- inputs -------------------------------------------------------------------------
    def set_lambda(self, i: int, lam: float) -> None:
        """Effectiveness of motor i (1..4): f_actual = lam f_cmd, applied from the next step."""
        if i not in (1, 2, 3, 4):
            raise ValueError(f"motor index {i!r} not in 1..4")
        lam = float(lam)
        if not 0.0 <= lam <= 1.0:  # also refuses NaN
            raise ValueError(f"lambda {lam!r} not in [0, 1]")
        self._lam_next[i - 1] = lam
        self._lam_set = True

    def place(self, x_nwu: float, y_nwu: float, yaw: float = 0.0) -> None:
        """Put the vehicle at rest on the ground at (x, y) [m] N-W-Up with heading
        ``yaw`` = psi [rad] (counter-clockwise from north, about +z up; NED yaw is -psi).
        Motors stopped."""
        self.rotor_speed = [0.0, 0.0, 0.0, 0.0]
        self.f_actual = [0.0, 0.0, 0.0, 0.0]
        self._set_ground(float(x_nwu), float(y_nwu), float(yaw))
        self.on_ground = True

    def set_state(self, pos_nwu=(0.0, 0.0, 0.0), quat=(1.0, 0.0, 0.0, 0.0),
                  v_b=(0.0, 0.0, 0.0), omega_b=(0.0, 0.0, 0.0), f_rotor=None) -> None:
        """Set the rigid-body state (model frames, SI) and the rotor thrusts [N] (rotor
        speeds follow from them; None: stopped). Airborne unless z <= 0 (then on the
        ground, level, with no touchdown recorded)."""
        n = math.sqrt(sum(float(c) * float(c) for c in quat))
        self._set_rigid(tuple(map(float, pos_nwu)), tuple(float(c) / n for c in quat),
                        tuple(map(float, v_b)), tuple(map(float, omega_b)))
        f = [0.0] * 4 if f_rotor is None else [float(x) for x in f_rotor]
        self.rotor_speed = [_sqrt(max(x, 0.0) * self._inv_k_f) for x in f]
        self.f_actual = f
        self.on_ground = False
        if self._z() <= 0.0:
            self._ground_contact()
            self.touchdown_speed = self._td_peak = 0.0

    def _set_rigid(self, pos, quat, v_b, omega_b) -> None:
        self._s = (*pos, *quat, *v_b, *omega_b)

    # --- the step -----------------------------------------------------------------------
    def step(self, f_cmd, dt: float) -> None:
        """Advance by dt [s] with commanded thrusts f_cmd [N] (motor 1..4): faults (Lambda)
        -> rotor model -> RK4 / RK2 -> quaternion renormalise -> ground clamp."""
        fmax = self.f_max
        c1, c2, c3, c4 = f_cmd
        # Clamp to [0, f_max]; NaN counts as 0 (comparisons with NaN are False).
        if not 0.0 <= c1 <= fmax:
            c1 = fmax if c1 > fmax else 0.0
        if not 0.0 <= c2 <= fmax:
            c2 = fmax if c2 > fmax else 0.0
        if not 0.0 <= c3 <= fmax:
            c3 = fmax if c3 > fmax else 0.0
        if not 0.0 <= c4 <= fmax:
            c4 = fmax if c4 > fmax else 0.0
        self.f_cmd = [c1, c2, c3, c4]
        if self._lam_set:
            self._lam_set = False
            if self._lam_next != self.lam:
                self.lam = list(self._lam_next)
        l1, l2, l3, l4 = self.lam
        if self.rotor_model:
            ik = self._inv_k_f
            a1, a2, a3, a4 = self.rotor_speed
            # Lambda scales the rotor's thrust (and drag torque) at a given speed, so a
            # fault acts at once; the speed follows the healthy command with its lag.
            w1, w2, w3, w4 = _sqrt(c1 * ik), _sqrt(c2 * ik), _sqrt(c3 * ik), _sqrt(c4 * ik)
            ka = self._k_f
            k1, k2, k3, k4 = l1 * ka, l2 * ka, l3 * ka, l4 * ka
            if self.on_ground:
                # the rotor lag alone, by the integrator's own end factor
                rho = rk4.rotor_factors(self.integrator)(dt / self._tau)[-1]
                a1 = w1 + (a1 - w1) * rho
                a2 = w2 + (a2 - w2) * rho
                a3 = w3 + (a3 - w3) * rho
                a4 = w4 + (a4 - w4) * rho
                if (k1 * a1 * a1 + k2 * a2 * a2 + k3 * a3 * a3 + k4 * a4 * a4) <= self._weight:
                    self._hold(k1 * a1 * a1, k2 * a2 * a2, k3 * a3 * a3, k4 * a4 * a4,
                               a1, a2, a3, a4)
                    return
                a1, a2, a3, a4 = self.rotor_speed  # lift-off: integrate this step in the air
            wnd = self.wind_nwu
            if wnd is None:
                self._s, (a1, a2, a3, a4) = self._step_rotor(self._s, dt, self._tau, a1, a2,
                                                             a3, a4, w1, w2, w3, w4, k1, k2,
                                                             k3, k4)
            else:
                self._s, (a1, a2, a3, a4) = self._windy[0](self._s, dt, self._tau, a1, a2,
                                                           a3, a4, w1, w2, w3, w4, k1, k2,
                                                           k3, k4, *wnd)
            self.rotor_speed = [a1, a2, a3, a4]
            self.f_actual = [k1 * a1 * a1, k2 * a2 * a2, k3 * a3 * a3, k4 * a4 * a4]
        else:
            f1, f2, f3, f4 = l1 * c1, l2 * c2, l3 * c3, l4 * c4
            if self.on_ground and f1 + f2 + f3 + f4 <= self._weight:
                ik = self._inv_k_f
                self._hold(f1, f2, f3, f4, _sqrt(c1 * ik), _sqrt(c2 * ik), _sqrt(c3 * ik),
                           _sqrt(c4 * ik))
                return
            wnd = self.wind_nwu
            if wnd is None:
                self._s = self._step_direct(self._s, dt, f1, f2, f3, f4)
            else:
                self._s = self._windy[1](self._s, dt, f1, f2, f3, f4, *wnd)
            self.f_actual = [f1, f2, f3, f4]
            ik = self._inv_k_f
            self.rotor_speed = [_sqrt(c1 * ik), _sqrt(c2 * ik), _sqrt(c3 * ik), _sqrt(c4 * ik)]
        if self._s[2] < 0.0:   # z [m] up (every model's state starts with x, y, z)
            self._ground_contact()
        else:
            self.on_ground = False

    def _hold(self, f1, f2, f3, f4, a1, a2, a3, a4) -> None:
        """On the ground with thrust below weight: the rigid-body state stays exactly."""
        self.f_actual = [f1, f2, f3, f4]
        self.rotor_speed = [a1, a2, a3, a4]

    def take_touchdown_peak(self) -> float:
        """Highest touchdown vertical speed [m/s] since the previous call (0.0 if none).
        A consumer polling slower than the physics (crash detection at the outer-loop
        rate) so misses no touchdown, even a hard one followed by a bounce."""
        v, self._td_peak = self._td_peak, 0.0
        return v

    # --- ground contact (kinematic clamp, as ArduPilot SITL) -----------------------------
    def _ground_contact(self) -> None:
        """Below the ground plane: record the touchdown speed (if it was airborne before
        this step), then sit level at rest, keeping x, y and the heading."""
        vz = self.v_nwu[2]
        if not self.on_ground:
            self.touchdown_speed = max(0.0, -vz)
            if self.touchdown_speed > self._td_peak:
                self._td_peak = self.touchdown_speed
        x, y, _ = self.pos_nwu
        self._set_ground(x, y, self.euler[2])
        self.on_ground = True

    def _z(self) -> float:
        return self._s[2]

    def _set_ground(self, x: float, y: float, psi: float) -> None:
        self._s = (x, y, 0.0, math.cos(psi / 2.0), 0.0, 0.0, math.sin(psi / 2.0),
                   0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    # --- read-outs (model frames) -------------------------------------------------------
    def state_vector(self) -> tuple[float, ...]:
        """The state now, an immutable tuple in the order of ``STATE`` (model frames, SI):
        a snapshot for `v_nwu_of` and `specific_force_of`."""
        return self._s

    def snapshot(self):
        """``(s, pose)``: the `state_vector()` s, and a 13-tuple with the pose where
        ``FULL_STATE`` has it: x, y, z [m] of O_B N-W-Up, qw, qx, qy, qz (F-L-U -> N-W-Up)
        and, after three entries that are no part of it, p, q, r [rad/s] F-L-U. One call
        for a reader that unpacks the pose every tick and reads the rest from s later
        (`v_nwu_of`, `specific_force_of`). Here the pose tuple is s itself (the three are
        u, v, w): nothing is built on the tick (a pose tuple built here cost ~600
        instructions per tick)."""
        return self._s, self._s

    @staticmethod
    def v_nwu_of(s) -> tuple[float, float, float]:
        """Velocity of O_B [m/s], N-W-Up, of a `state_vector()` snapshot."""
        _, _, _, qw, qx, qy, qz, u, v, w, _, _, _ = s
        (r11, r12, r13), (r21, r22, r23), (r31, r32, r33) = quat_to_rotation(qw, qx, qy, qz)
        return (r11 * u + r12 * v + r13 * w, r21 * u + r22 * v + r23 * w,
                r31 * u + r32 * v + r33 * w)

    def specific_force_of(self, s, f_actual, on_ground: bool) -> tuple[float, float, float]:
        """What an accelerometer at O_B reads [m/s^2], body F-L-U: acceleration minus
        gravity (at rest on the ground: (0, 0, +g)), of a `state_vector()` snapshot with
        rotor thrusts ``f_actual`` [N]: a reader computes it later, only when needed."""
        _, _, _, qw, qx, qy, qz, u, v, w, p, q, r = s
        r31 = 2.0 * (qx * qz - qw * qy)
        r32 = 2.0 * (qy * qz + qw * qx)
        r33 = 1.0 - 2.0 * (qx * qx + qy * qy)
        g = self.g
        if on_ground:
            return (g * r31, g * r32, g * r33)
        wnd = self.wind_nwu
        if wnd is None:
            k = self._deriv(qw, qx, qy, qz, u, v, w, p, q, r, *self._prop(*f_actual))
        else:
            k = self._windy[2](qw, qx, qy, qz, u, v, w, p, q, r, *self._prop(*f_actual), *wnd)
        # body-frame rate of v plus omega x v: the inertial acceleration in body axes
        return (k[7] + q * w - r * v + g * r31, k[8] + r * u - p * w + g * r32,
                k[9] + p * v - q * u + g * r33)

    @property
    def pos_nwu(self) -> tuple[float, float, float]:
        """Position of O_B [m], N-W-Up, relative to home."""
        return self._s[0:3]

    @property
    def quat(self) -> tuple[float, float, float, float]:
        """Attitude (w, x, y, z), rotating body F-L-U into N-W-Up."""
        return self._s[3:7]

    @property
    def v_b(self) -> tuple[float, float, float]:
        """Velocity of O_B [m/s], body F-L-U."""
        return self._s[7:10]

    @property
    def omega_b(self) -> tuple[float, float, float]:
        """Angular rate [rad/s], body F-L-U."""
        return self._s[10:13]

    @property
    def v_nwu(self) -> tuple[float, float, float]:
        """Velocity of O_B [m/s], N-W-Up."""
        return self.v_nwu_of(self._s)

    @property
    def rotation(self) -> tuple[tuple[float, float, float], ...]:
        """R (body F-L-U -> N-W-Up) as rows."""
        return quat_to_rotation(*self.quat)

    @property
    def euler(self) -> tuple[float, float, float]:
        """(phi, theta, psi) [rad] of R = Rz(psi) Ry(theta) Rx(phi), model frames."""
        return rotation_to_euler(self.rotation)

    @property
    def specific_force_b(self) -> tuple[float, float, float]:
        """`specific_force_of` the state now [m/s^2], body F-L-U."""
        return self.specific_force_of(self._s, self.f_actual, self.on_ground)

    def readout(self):
        """(pos_nwu, v_nwu, quat, omega_b, specific_force_b) in one pass, for the per-tick
        state update."""
        s, (x, y, z, qw, qx, qy, qz, _, _, _, p, q, r) = self.snapshot()
        return ((x, y, z), self.v_nwu_of(s), (qw, qx, qy, qz), (p, q, r),
                self.specific_force_of(s, self.f_actual, self.on_ground))

    def propulsion(self) -> tuple[float, float, float, float]:
        """(u_f [N], tau_p, tau_q, tau_r [N m] F-L-U about O_B) of the rotor thrusts now,
        from the motor table (= `Mixer.forward` of f_actual)."""
        return self._prop(*self.f_actual)

    def derivative(self) -> tuple[float, ...]:
        """State derivative at the current state, rotor thrusts and wind (ignoring the
        ground), in the order of ``STATE`` (for tests and tools)."""
        if self.wind_nwu is None:
            return self._deriv(*self._s[self._lo:], *self.propulsion())
        return self._windy[2](*self._s[self._lo:], *self.propulsion(), *self.wind_nwu)


def quat_to_rotation(qw, qx, qy, qz):
    """Rotation matrix (rows) of a unit quaternion (w, x, y, z)."""
    return ((1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy - qw * qz), 2.0 * (qx * qz + qw * qy)),
            (2.0 * (qx * qy + qw * qz), 1.0 - 2.0 * (qx * qx + qz * qz), 2.0 * (qy * qz - qw * qx)),
            (2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy)))


def rotation_to_euler(rot):
    """(phi, theta, psi) [rad] with R = Rz(psi) Ry(theta) Rx(phi); theta in [-pi/2, pi/2]."""
    (r11, _, _), (r21, _, _), (r31, r32, r33) = rot
    return (math.atan2(r32, r33), -math.asin(max(-1.0, min(1.0, r31))), math.atan2(r21, r11))


def euler_to_quat(phi, theta, psi):
    """Unit quaternion (w, x, y, z) of R = Rz(psi) Ry(theta) Rx(phi)."""
    cf, sf = math.cos(phi / 2.0), math.sin(phi / 2.0)
    ct, st = math.cos(theta / 2.0), math.sin(theta / 2.0)
    cp, sp = math.cos(psi / 2.0), math.sin(psi / 2.0)
    return (cp * ct * cf + sp * st * sf, cp * ct * sf - sp * st * cf,
            cp * st * cf + sp * ct * sf, sp * ct * cf - cp * st * sf)
