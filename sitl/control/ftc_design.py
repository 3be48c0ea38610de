"""Set-up of the rotor-loss fault-tolerant mode (numpy, never on the hot path): the relaxed
hover of Mueller and D'Andrea (ICRA 2014, "Stability and control of a quadrocopter despite
the complete loss of one, two, or three propellers") for this airframe, and LQR gains for
the reduced attitude around it, scheduled over the spin rate.

Frames: body FRD, inertial NED (the controller's frames). The vehicle gives up yaw: with
one rotor lost the remaining three rotors set the collective S and the roll and pitch
torques (a 3x3 solve); the yaw torque follows and spins the vehicle up until rotor drag
k_r balances it. In the relaxed hover the angular velocity omega is constant in the body
and parallel to a body-fixed axis n, which points along the thrust's mean direction
(``n_z < 0``: up); the body z axis cones around n. The heavily loaded pair of rotors
sits beside the lost one; the rotor opposite the lost one carries a small thrust f_opp
whose pitch moment is balanced by the gyroscopic moment (Ixx - Izz) p r.

Reduced-attitude model (per spin rate r, r held): state
``x = (dp, dq, de_x, de_y, dtau_x, dtau_y)`` with e = R^T t (the desired thrust direction
t, NED, seen in the body), rates p, q [rad/s] FRD, and the actual torques [N m] lagging the
commanded ones by the rotor time constant; input ``u = (dtau_x, dtau_y)`` commanded [N m].
Linearised numerically, discretised (matrix exponential), then the discrete Riccati
equation is solved by the structured doubling iteration.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# Schedule: spin rates as fractions of the relaxed-hover spin rate.
SCHEDULE_LO, SCHEDULE_HI, SCHEDULE_N = 0.05, 1.4, 56
# LQR weights: reduced-attitude error 1 per 0.07 (about 4 deg), rate error 1 per 2.1 rad/s,
# torque 1 per 0.03 N m. Tuned at the 4 ms step of 250 Hz physics (issue 17): the weights
# of 1 kHz (0.05, 3 rad/s) sank 2.3 m after a rotor loss at 20 m there, these 1.1 m (0.7 m
# at 500 Hz).
_Q_E, _Q_W, _R_U = 0.5 / 0.05 ** 2, 2.0 / 3.0 ** 2, 1.0 / 0.03 ** 2


@dataclass
class Airframe3:
    """What the design needs, FRD: B_frd rows (collective, tau_x, tau_y, tau_z) per motor."""
    m: float
    g: float
    f_max: float
    J: tuple[float, float, float]   # [kg m^2] principal inertia (x, y, z)
    k_r: float                      # [N m s/rad]
    tau_m: float                    # [s] rotor lag (0: direct thrust)
    B: np.ndarray                   # 4x4, FRD torques


@dataclass
class Design:
    """Everything the runtime needs for one lost motor, as plain floats."""
    lost: int                       # motor 1..4
    motors: tuple[int, int, int]    # remaining motors (0-based)
    opp: int                        # index into motors of the rotor opposite the lost one
    M_inv: tuple                    # 3x3 rows: (S, tau_x, tau_y) -> remaining thrusts
    yaw_row: tuple                  # tau_z [N m] per remaining thrust
    r_bar: float                    # [rad/s] relaxed-hover spin rate (FRD z)
    f_bar: tuple                    # [N] relaxed-hover thrusts of the remaining motors
    tilt_bar: float                 # [rad] angle between n and the body z axis
    margin: float                   # [N] smallest distance of f_bar from 0 or f_max
    r_grid: tuple                   # [rad/s] scheduled spin rates (same sign as r_bar)
    # per grid point: (p, q, e_x, e_y, e_z, tau_x, tau_y, K(2x6 flattened, 12))
    rows: tuple
    pqS_bar: tuple                  # relaxed hover: p, q [rad/s] FRD, collective S [N]


def airframe_from(af, mixer) -> Airframe3:
    """The design's view of a `sitl.model.airframe.Airframe` and its `Mixer` (FLU rows)."""
    J = (af.inertia[0][0], af.inertia[1][1], af.inertia[2][2])
    tau = af.tau_motor if af.rotor_model else 0.0
    B = np.diag([1.0, 1.0, -1.0, -1.0]) @ np.array(mixer.B, dtype=float)  # FLU -> FRD
    return Airframe3(af.m, af.g, af.f_max, J, af.k_r, tau, B)


def _split(a: Airframe3, lost: int):
    rem = tuple(i for i in range(4) if i != lost - 1)
    s = np.sign(a.B[3, lost - 1])
    opp = [k for k, i in enumerate(rem) if np.sign(a.B[3, i]) == s]
    if len(opp) != 1:
        raise ValueError("airframe has no single rotor opposite the lost one")
    return rem, opp[0]


def _thrusts(S: float, f_opp: float, opp: int):
    """Remaining thrusts: f_opp on the opposite rotor, the rest of S split equally."""
    f = [(S - f_opp) / 2.0] * 3
    f[opp] = f_opp
    return np.array(f)


def _residual(a: Airframe3, rem, opp, f_opp, p, q, r, S, with_yaw: bool):
    J = np.array(a.J)
    w = np.array([p, q, r])
    tau = a.B[1:4, list(rem)] @ _thrusts(S, f_opp, opp)
    mom = tau - a.k_r * w - np.cross(w, J * w)
    thrust = S * abs(r) / np.linalg.norm(w) - a.m * a.g
    return np.array([mom[0], mom[1], mom[2] if with_yaw else 0.0, thrust])


def equilibrium(a: Airframe3, lost: int, f_opp: float, r_fixed: float | None = None,
                x0=None):
    """(p, q, r, S) with omega constant and thrust balancing weight along omega. With
    r_fixed the yaw balance is dropped (quasi-equilibrium during spin-up). None if no
    solution."""
    rem, opp = _split(a, lost)
    yaw_sign = np.sign(a.B[3, [i for k, i in enumerate(rem) if k != opp][0]])
    if x0 is None:
        r0 = yaw_sign * a.m * a.g * abs(a.B[3, rem[0]]) / a.k_r
        x0 = (0.0, 0.0, r_fixed if r_fixed is not None else r0, a.m * a.g)
    x = np.array(x0, dtype=float)
    idx = [0, 1, 2, 3] if r_fixed is None else [0, 1, 3]
    if r_fixed is not None:
        x[2] = r_fixed
    for _ in range(60):
        F = _residual(a, rem, opp, f_opp, *x, r_fixed is None)[idx]
        if np.max(np.abs(F)) < 1e-12:
            return tuple(x)
        Jm = np.zeros((len(idx), len(idx)))
        for k, j in enumerate(idx):
            h = 1e-7 * max(1.0, abs(x[j]))
            xp = x.copy()
            xp[j] += h
            Fp = _residual(a, rem, opp, f_opp, *xp, r_fixed is None)[idx]
            Jm[:, k] = (Fp - F) / h
        try:
            step = np.linalg.solve(Jm, -F)
        except np.linalg.LinAlgError:
            return None
        x[idx] += step
        if not np.all(np.isfinite(x)):
            return None
    F = _residual(a, rem, opp, f_opp, *x, r_fixed is None)
    return tuple(x) if np.max(np.abs(F)) < 1e-8 else None


def relaxed_hover(a: Airframe3, lost: int):
    """Choose f_opp for the largest thrust margin (every remaining rotor away from 0 and
    f_max) with the axis tilt below 35 deg. Returns (f_opp, (p, q, r, S), margin)."""
    rem, opp = _split(a, lost)
    best = None
    x0 = None
    for f_opp in np.linspace(0.01, 0.6, 119) * a.f_max:
        x = equilibrium(a, lost, float(f_opp), x0=x0)
        if x is None:
            continue
        x0 = x
        p, q, r, S = x
        f = _thrusts(S, f_opp, opp)
        tilt = math.atan2(math.hypot(p, q), abs(r))
        margin = float(min(f.min(), (a.f_max - f).min()))
        if tilt < math.radians(35.0) and (best is None or margin > best[2]):
            best = (float(f_opp), x, margin)
    if best is None:
        raise ValueError(f"no relaxed hover with motor {lost} lost")
    return best


def _expm(M: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring with a Taylor series (small matrices)."""
    n = max(0, int(math.ceil(math.log2(max(np.linalg.norm(M, 1), 1e-300)))) + 1)
    A = M / (2.0 ** n)
    E, T = np.eye(len(M)), np.eye(len(M))
    for k in range(1, 16):
        T = T @ A / k
        E = E + T
    for _ in range(n):
        E = E @ E
    return E


def dare(A, B, Q, R, iters: int = 60):
    """Discrete algebraic Riccati equation by structured doubling: P with
    P = A'PA - A'PB (R + B'PB)^-1 B'PA + Q."""
    n = len(A)
    Ak, Gk, Hk = A.copy(), B @ np.linalg.solve(R, B.T), Q.copy()
    for _ in range(iters):
        W = np.linalg.inv(np.eye(n) + Gk @ Hk)
        A1 = Ak @ W @ Ak
        G1 = Gk + Ak @ W @ Gk @ Ak.T
        H1 = Hk + Ak.T @ Hk @ W @ Ak
        done = np.max(np.abs(H1 - Hk)) <= 1e-12 * max(1.0, np.max(np.abs(H1)))
        Ak, Gk, Hk = A1, G1, H1
        if done:
            break
    return Hk


def _reduced(a: Airframe3, r: float, x):
    """Continuous reduced-attitude dynamics at spin rate r (held): (x6, u2) -> xdot6,
    absolute values (p, q, e_x, e_y, tau_x, tau_y), commanded (tau_x, tau_y)."""
    Jx, Jy, Jz = a.J
    p, q, ex, ey, tx, ty = x[:6]
    ux, uy = x[6:8]
    ez = -math.sqrt(max(0.0, 1.0 - ex * ex - ey * ey))
    if a.tau_m > 0.0:
        dtx, dty = (ux - tx) / a.tau_m, (uy - ty) / a.tau_m
    else:
        tx, ty, dtx, dty = ux, uy, 0.0, 0.0
    return np.array([(tx - a.k_r * p + (Jy - Jz) * q * r) / Jx,
                     (ty - a.k_r * q + (Jz - Jx) * r * p) / Jy,
                     ey * r - ez * q,       # e_dot = e x omega
                     ez * p - ex * r,
                     dtx, dty])


def lqr_at(a: Airframe3, r: float, p: float, q: float, tx: float, ty: float, dt: float):
    """Discrete LQR gain K (2x6) at the quasi-equilibrium (p, q, r), tau = (tx, ty)."""
    w = math.sqrt(p * p + q * q + r * r)
    s = -1.0 if r > 0.0 else 1.0            # e = s omega / |omega| has e_z < 0
    x0 = np.array([p, q, s * p / w, s * q / w, tx, ty, tx, ty])
    n = 6
    Jac = np.zeros((n, 8))
    for j in range(8):
        h = 1e-6 * max(1.0, abs(x0[j]))
        xp, xm = x0.copy(), x0.copy()
        xp[j] += h
        xm[j] -= h
        Jac[:, j] = (_reduced(a, r, xp) - _reduced(a, r, xm)) / (2.0 * h)
    Ac, Bc = Jac[:, :n], Jac[:, n:]
    if a.tau_m <= 0.0:   # no lag states: they are constant, not controlled
        Ac[4:, :] = 0.0
    M = np.zeros((n + 2, n + 2))
    M[:n, :n], M[:n, n:] = Ac * dt, Bc * dt
    E = _expm(M)
    Ad, Bd = E[:n, :n], E[:n, n:]
    Q = np.diag([_Q_W, _Q_W, _Q_E, _Q_E, 0.0, 0.0])
    if a.tau_m <= 0.0:
        Ad[4:, :] = 0.0
        Ad[4, 4] = Ad[5, 5] = 0.0
    R = np.diag([_R_U, _R_U])
    P = dare(Ad, Bd, Q, R)
    K = np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
    if a.tau_m <= 0.0:
        K[:, 4:] = 0.0
    return K, Ad, Bd, (s * p / w, s * q / w, -abs(r) / w)


def design(a: Airframe3, lost: int, dt: float) -> Design:
    """The relaxed hover and the scheduled LQR gains for motor ``lost`` (1..4)."""
    rem, opp = _split(a, lost)
    f_opp, (p, q, r, S), margin = relaxed_hover(a, lost)
    f_bar = _thrusts(S, f_opp, opp)
    Mr = a.B[0:3, list(rem)]
    M_inv = np.linalg.inv(Mr)
    rows, grid = [], []
    x0 = None
    for frac in np.linspace(SCHEDULE_LO, SCHEDULE_HI, SCHEDULE_N):
        rk = float(r * frac)
        # f_opp ~ r^2 keeps the axis tilt about constant (gyroscopic moment ~ r^2 tilt)
        fo = float(min(f_opp * frac * frac, 0.9 * a.f_max))
        x = equilibrium(a, lost, fo, r_fixed=rk, x0=x0)
        if x is None:
            continue
        x0 = x
        pk, qk, _, Sk = x
        tau = a.B[1:3, list(rem)] @ _thrusts(Sk, fo, opp)
        K, _, _, e = lqr_at(a, rk, pk, qk, float(tau[0]), float(tau[1]), dt)
        grid.append(rk)
        rows.append(tuple(map(float, (pk, qk, *e, tau[0], tau[1], *K.ravel()))))
    if len(rows) != SCHEDULE_N:    # the runtime indexes a uniform grid
        raise ValueError(f"gain schedule incomplete with motor {lost} lost")
    return Design(lost, rem, opp, tuple(tuple(map(float, row)) for row in M_inv),
                  tuple(map(float, a.B[3, list(rem)])), float(r), tuple(map(float, f_bar)),
                  float(math.atan2(math.hypot(p, q), abs(r))), float(margin), tuple(grid),
                  tuple(rows), (float(p), float(q), float(S)))
