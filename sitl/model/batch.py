"""Many vehicles at once: the full model (same equations as the single vehicle) over
numpy arrays, one column per vehicle. Same step order as `Quadrotor.step`: Lambda ->
rotor model -> RK4 (or RK2) -> quaternion renormalise -> kinematic ground clamp.

`reference_step` is plain RK4 (or the midpoint rule) of the reference derivative over
arrays: the batch steps with RK4, and the fused single-vehicle steps are checked
bit-identical to it.

Frames: N-W-Up / F-L-U, as `sitl.model.physics`. For campaigns and studies, where numpy's
per-call cost is spread over N vehicles.
"""
from __future__ import annotations

import numpy as np

from sitl.model.airframe import Airframe
from sitl.model.dynamics import Equations, compile_deriv, compile_post, compile_propulsion
from sitl.model.dynamics import full_equations, post_targets
from sitl.model.rk4 import rotor_factors


def reference_step(eq: Equations, method: str = "rk4"):
    """Plain RK4 (``method="rk2"``: the midpoint rule) of `compile_deriv(eq)`:
    ``step(s, h, props) -> s_new`` with s an array (n,) or (n, N) in ``eq.state`` order,
    h [s] and props the (fz, tx, ty, tz) of each stage (four; two for rk2); ``eq.post``
    applied at the end. ``inputs``: the values of ``eq.inputs`` (the wind), held over the
    step."""
    D, post = compile_deriv(eq), compile_post(eq, sqrt=np.sqrt)
    lo = len(eq.state) - len(eq.args)
    at = [eq.state.index(n) for n in post_targets(eq)]
    assert eq.state[lo:] == eq.args and method in ("rk4", "rk2")

    def step(s, h, props, inputs=()):
        hh = 0.5 * h
        k1 = np.array(D(*s[lo:], *props[0], *inputs))
        k2 = np.array(D(*(s[lo:] + hh * k1[lo:]), *props[1], *inputs))
        if method == "rk2":
            s = s + h * k2
        else:
            k3 = np.array(D(*(s[lo:] + hh * k2[lo:]), *props[2], *inputs))
            k4 = np.array(D(*(s[lo:] + h * k3[lo:]), *props[3], *inputs))
            s = s + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        s[at] = post(*s)
        return s
    return step


def rotor_stages(x: float, a, w, method: str = "rk4"):
    """Rotor speeds [rad/s] at the stages of ``method`` (four for RK4, two for RK2) and at
    the end of a step of x = h / tau (`sitl.model.rk4`), from the speeds a and the
    commands w (arrays)."""
    *rho, end = rotor_factors(method)(x)
    e = a - w
    return (a, *(w + e * r for r in rho)), w + e * end


class QuadrotorBatch:
    """N quadrotors sharing one airframe. Arrays (row = quantity, column = vehicle):
    ``s`` (13, N) `FULL_STATE`; ``rotor_speed`` (4, N) [rad/s]; ``lam`` (4, N);
    ``f_cmd``, ``f_actual`` (4, N) [N]; ``on_ground`` (N,); ``touchdown_speed`` (N,) [m/s].
    ``integrator``: rk4 | rk2, as `Quadrotor`'s.
    """

    def __init__(self, af: Airframe, n: int, integrator: str = "rk4"):
        self.af, self.n, self.integrator = af, int(n), integrator
        eq = full_equations(af)
        self._rk = reference_step(eq, integrator)
        self._prop = compile_propulsion(eq)
        self._k_f = af.k_f
        self._weight = af.m * af.g
        self.s = np.zeros((13, self.n))
        self.s[3] = 1.0
        self.rotor_speed = np.zeros((4, self.n))
        self.lam = np.ones((4, self.n))
        self.f_cmd = np.zeros((4, self.n))
        self.f_actual = np.zeros((4, self.n))
        self.on_ground = np.ones(self.n, dtype=bool)
        self.touchdown_speed = np.zeros(self.n)

    def set_lambda(self, i: int, lam) -> None:
        """Effectiveness of motor i (1..4) for every vehicle (scalar or (N,) array)."""
        lam = np.broadcast_to(np.asarray(lam, dtype=float), (self.n,))
        if i not in (1, 2, 3, 4) or not np.all((lam >= 0.0) & (lam <= 1.0)):
            raise ValueError("motor index must be 1..4 and lambda in [0, 1]")
        self.lam[i - 1] = lam

    def step(self, f_cmd, dt: float) -> None:
        """Advance all vehicles by dt [s]; f_cmd (4, N) commanded thrusts [N]."""
        af = self.af
        c = np.asarray(f_cmd, dtype=float)
        c = np.minimum(np.where(c > 0.0, c, 0.0), af.f_max)  # NaN -> 0 (NaN > 0 is False)
        self.f_cmd = c
        k = self.lam * self._k_f
        if af.rotor_model:
            stages, a_new = rotor_stages(dt / af.tau_motor, self.rotor_speed,
                                         np.sqrt(c / self._k_f), self.integrator)
        else:
            # Direct thrust: f = lambda f_cmd via an equivalent speed (k a^2 = lambda c).
            a_new = np.sqrt(c / self._k_f)
            stages = (a_new,) * (2 if self.integrator == "rk2" else 4)
        s0 = self.s
        s = self._rk(s0, dt, [self._prop(*(k * a * a)) for a in stages])
        f_act = k * a_new * a_new
        if self.on_ground.any():
            held = self.on_ground & (f_act.sum(axis=0) <= self._weight)
            s[:, held] = s0[:, held]
        else:
            held = self.on_ground
        # Ground contact: record the touchdown speed, then sit level at rest (keep yaw).
        hit = s[2] < 0.0
        if hit.any():
            qw, qx, qy, qz = s[3:7, hit]
            u, v, w = s[7:10, hit]
            vz = (2.0 * (qx * qz - qw * qy) * u + 2.0 * (qy * qz + qw * qx) * v
                  + (1.0 - 2.0 * (qx * qx + qy * qy)) * w)
            fresh = ~self.on_ground[hit]
            td = self.touchdown_speed[hit]
            td[fresh] = np.maximum(0.0, -vz[fresh])
            self.touchdown_speed[hit] = td
            psi = np.arctan2(2.0 * (qx * qy + qw * qz), 1.0 - 2.0 * (qy * qy + qz * qz))
            g = np.zeros((13, int(hit.sum())))
            g[0:2] = s[0:2, hit]
            g[3] = np.cos(0.5 * psi)
            g[6] = np.sin(0.5 * psi)
            s[:, hit] = g
            self.on_ground = held | hit
        else:
            self.on_ground = held
        self.s = s
        self.rotor_speed = a_new
        self.f_actual = f_act
