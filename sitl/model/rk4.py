"""Fixed-step RK4 steps over flat float tuples (the single-vehicle hot path).

Rotor model: each rotor speed a_i follows its command w_i with a first-order lag
(a_dot = (w - a) / tau). That ODE is linear and decoupled from the body, so RK4's stage
values have a closed form: a_k = w + (a - w) rho_k with x = h / tau and
rho_2 = 1 - x/2, rho_3 = 1 - x/2 + x^2/4, rho_4 = 1 - x + x^2/2 - x^3/4, and the step
ends at w + (a - w) (1 - x + x^2/2 - x^3/6 + x^4/24): exactly what RK4 on the full
17-state system gives, without carrying the rotor states through the stages.

Thrust of rotor i at speed a: f = k_i a^2 with k_i = lambda_i C_T rho A r^2.
"""
from __future__ import annotations

import math

from sitl.model.airframe import Airframe
from sitl.model.dynamics import make_full_deriv

_sqrt = math.sqrt


def rotor_rho(x: float) -> tuple[float, float, float, float]:
    """Stage factors (rho_2, rho_3, rho_4, rho_end) for x = h / tau (see module doc)."""
    return (1.0 - 0.5 * x,
            1.0 - 0.5 * x + 0.25 * x * x,
            1.0 - x + 0.5 * x * x - 0.25 * x * x * x,
            1.0 - x + x * x * (0.5 - x * (1.0 / 6.0 - x / 24.0)))


def make_full_step(af: Airframe):
    """Return ``step(s, h, tau, a1..a4, w1..w4, k1..k4) -> (s_new, (a1..a4)_new)`` for the
    full model with the rotor lag. s: the 13-tuple `FULL_STATE`; h [s]; tau [s];
    a: rotor speeds [rad/s]; w: commanded speeds [rad/s]; k: thrust gains [N s^2/rad^2]."""
    D = make_full_deriv(af)
    l, d = af.l, af.d

    def step(s, h, tau, a1, a2, a3, a4, w1, w2, w3, w4, k1, k2, k3, k4):
        x, y, z, qw, qx, qy, qz, u, v, w, p, q, r = s
        rh2, rh3, rh4, rhn = rotor_rho(h / tau)
        e1, e2, e3, e4 = a1 - w1, a2 - w2, a3 - w3, a4 - w4
        hh = 0.5 * h
        # stage 1
        f1, f2, f3, f4 = k1 * a1 * a1, k2 * a2 * a2, k3 * a3 * a3, k4 * a4 * a4
        (A0, A1, A2, A3, A4, A5, A6, A7, A8, A9, A10, A11, A12) = D(
            qw, qx, qy, qz, u, v, w, p, q, r,
            f1 + f2 + f3 + f4, l * (f4 - f2), l * (f3 - f1), d * (f1 - f2 + f3 - f4))
        # stage 2
        b1, b2, b3, b4 = w1 + e1 * rh2, w2 + e2 * rh2, w3 + e3 * rh2, w4 + e4 * rh2
        f1, f2, f3, f4 = k1 * b1 * b1, k2 * b2 * b2, k3 * b3 * b3, k4 * b4 * b4
        (B0, B1, B2, B3, B4, B5, B6, B7, B8, B9, B10, B11, B12) = D(
            qw + hh * A3, qx + hh * A4, qy + hh * A5, qz + hh * A6,
            u + hh * A7, v + hh * A8, w + hh * A9, p + hh * A10, q + hh * A11, r + hh * A12,
            f1 + f2 + f3 + f4, l * (f4 - f2), l * (f3 - f1), d * (f1 - f2 + f3 - f4))
        # stage 3
        b1, b2, b3, b4 = w1 + e1 * rh3, w2 + e2 * rh3, w3 + e3 * rh3, w4 + e4 * rh3
        f1, f2, f3, f4 = k1 * b1 * b1, k2 * b2 * b2, k3 * b3 * b3, k4 * b4 * b4
        (C0, C1, C2, C3, C4, C5, C6, C7, C8, C9, C10, C11, C12) = D(
            qw + hh * B3, qx + hh * B4, qy + hh * B5, qz + hh * B6,
            u + hh * B7, v + hh * B8, w + hh * B9, p + hh * B10, q + hh * B11, r + hh * B12,
            f1 + f2 + f3 + f4, l * (f4 - f2), l * (f3 - f1), d * (f1 - f2 + f3 - f4))
        # stage 4
        b1, b2, b3, b4 = w1 + e1 * rh4, w2 + e2 * rh4, w3 + e3 * rh4, w4 + e4 * rh4
        f1, f2, f3, f4 = k1 * b1 * b1, k2 * b2 * b2, k3 * b3 * b3, k4 * b4 * b4
        (E0, E1, E2, E3, E4, E5, E6, E7, E8, E9, E10, E11, E12) = D(
            qw + h * C3, qx + h * C4, qy + h * C5, qz + h * C6,
            u + h * C7, v + h * C8, w + h * C9, p + h * C10, q + h * C11, r + h * C12,
            f1 + f2 + f3 + f4, l * (f4 - f2), l * (f3 - f1), d * (f1 - f2 + f3 - f4))
        h6 = h / 6.0
        qw += h6 * (A3 + 2.0 * (B3 + C3) + E3)
        qx += h6 * (A4 + 2.0 * (B4 + C4) + E4)
        qy += h6 * (A5 + 2.0 * (B5 + C5) + E5)
        qz += h6 * (A6 + 2.0 * (B6 + C6) + E6)
        n = 1.0 / _sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        return ((x + h6 * (A0 + 2.0 * (B0 + C0) + E0),
                 y + h6 * (A1 + 2.0 * (B1 + C1) + E1),
                 z + h6 * (A2 + 2.0 * (B2 + C2) + E2),
                 qw * n, qx * n, qy * n, qz * n,
                 u + h6 * (A7 + 2.0 * (B7 + C7) + E7),
                 v + h6 * (A8 + 2.0 * (B8 + C8) + E8),
                 w + h6 * (A9 + 2.0 * (B9 + C9) + E9),
                 p + h6 * (A10 + 2.0 * (B10 + C10) + E10),
                 q + h6 * (A11 + 2.0 * (B11 + C11) + E11),
                 r + h6 * (A12 + 2.0 * (B12 + C12) + E12)),
                (w1 + e1 * rhn, w2 + e2 * rhn, w3 + e3 * rhn, w4 + e4 * rhn))

    return step


def make_full_step_direct(af: Airframe):
    """Return ``step(s, h, f1..f4) -> s_new``: the full model with constant thrusts [N]
    over the step (the paper's direct-thrust form)."""
    D = make_full_deriv(af)
    l, d = af.l, af.d

    def step(s, h, f1, f2, f3, f4):
        x, y, z, qw, qx, qy, qz, u, v, w, p, q, r = s
        fz, tx, ty, tz = f1 + f2 + f3 + f4, l * (f4 - f2), l * (f3 - f1), d * (f1 - f2 + f3 - f4)
        hh = 0.5 * h
        (A0, A1, A2, A3, A4, A5, A6, A7, A8, A9, A10, A11, A12) = D(
            qw, qx, qy, qz, u, v, w, p, q, r, fz, tx, ty, tz)
        (B0, B1, B2, B3, B4, B5, B6, B7, B8, B9, B10, B11, B12) = D(
            qw + hh * A3, qx + hh * A4, qy + hh * A5, qz + hh * A6,
            u + hh * A7, v + hh * A8, w + hh * A9, p + hh * A10, q + hh * A11, r + hh * A12,
            fz, tx, ty, tz)
        (C0, C1, C2, C3, C4, C5, C6, C7, C8, C9, C10, C11, C12) = D(
            qw + hh * B3, qx + hh * B4, qy + hh * B5, qz + hh * B6,
            u + hh * B7, v + hh * B8, w + hh * B9, p + hh * B10, q + hh * B11, r + hh * B12,
            fz, tx, ty, tz)
        (E0, E1, E2, E3, E4, E5, E6, E7, E8, E9, E10, E11, E12) = D(
            qw + h * C3, qx + h * C4, qy + h * C5, qz + h * C6,
            u + h * C7, v + h * C8, w + h * C9, p + h * C10, q + h * C11, r + h * C12,
            fz, tx, ty, tz)
        h6 = h / 6.0
        qw += h6 * (A3 + 2.0 * (B3 + C3) + E3)
        qx += h6 * (A4 + 2.0 * (B4 + C4) + E4)
        qy += h6 * (A5 + 2.0 * (B5 + C5) + E5)
        qz += h6 * (A6 + 2.0 * (B6 + C6) + E6)
        n = 1.0 / _sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        return (x + h6 * (A0 + 2.0 * (B0 + C0) + E0),
                y + h6 * (A1 + 2.0 * (B1 + C1) + E1),
                z + h6 * (A2 + 2.0 * (B2 + C2) + E2),
                qw * n, qx * n, qy * n, qz * n,
                u + h6 * (A7 + 2.0 * (B7 + C7) + E7),
                v + h6 * (A8 + 2.0 * (B8 + C8) + E8),
                w + h6 * (A9 + 2.0 * (B9 + C9) + E9),
                p + h6 * (A10 + 2.0 * (B10 + C10) + E10),
                q + h6 * (A11 + 2.0 * (B11 + C11) + E11),
                r + h6 * (A12 + 2.0 * (B12 + C12) + E12))

    return step


def make_generic_step(deriv, l: float, d: float, n: int):
    """RK4 for any state layout: ``deriv(*s, fz, tx, ty, tz)`` -> rates of the n-tuple s.
    Returns ``step(s, h, tau, a1..a4, w1..w4, k1..k4)`` like `make_full_step` (with
    tau = 0 meaning constant thrusts k_i: the direct form). No renormalisation."""
    idx = range(n)

    def prop(f1, f2, f3, f4):
        return (f1 + f2 + f3 + f4, l * (f4 - f2), l * (f3 - f1), d * (f1 - f2 + f3 - f4))

    def step(s, h, tau, a1, a2, a3, a4, w1, w2, w3, w4, k1, k2, k3, k4):
        a, wc, k = (a1, a2, a3, a4), (w1, w2, w3, w4), (k1, k2, k3, k4)
        if tau > 0.0:
            rh = rotor_rho(h / tau)
            fs = [prop(*(k[i] * a[i] * a[i] for i in range(4)))]
            for rk in rh[:3]:
                b = [wc[i] + (a[i] - wc[i]) * rk for i in range(4)]
                fs.append(prop(*(k[i] * b[i] * b[i] for i in range(4))))
            a_new = tuple(wc[i] + (a[i] - wc[i]) * rh[3] for i in range(4))
        else:
            fs = [prop(k1, k2, k3, k4)] * 4
            a_new = a
        K1 = deriv(*s, *fs[0])
        K2 = deriv(*[s[i] + 0.5 * h * K1[i] for i in idx], *fs[1])
        K3 = deriv(*[s[i] + 0.5 * h * K2[i] for i in idx], *fs[2])
        K4 = deriv(*[s[i] + h * K3[i] for i in idx], *fs[3])
        h6 = h / 6.0
        return (tuple(s[i] + h6 * (K1[i] + 2.0 * (K2[i] + K3[i]) + K4[i]) for i in idx), a_new)

    return step


# --- fused step (principal axes) ---------------------------------------------------------
# `make_full_step` with the derivative of `dynamics._make_principal_deriv` written into each
# stage and the airframe's constants as literals: no call, tuple or unpacking per stage.
# Every expression is the one of the unfused pair, in the same order, so the result is
# bit-identical (tests/test_model_fused.py); only the layout is generated.
_STAGE = """
    f1, f2, f3, f4 = k1 * {b}1 * {b}1, k2 * {b}2 * {b}2, k3 * {b}3 * {b}3, k4 * {b}4 * {b}4
    fz, tx, ty, tz = f1 + f2 + f3 + f4, {L} * (f4 - f2), {L} * (f3 - f1), {D} * (f1 - f2 + f3 - f4)
    xx = {qx} * {qx}
    yy = {qy} * {qy}
    zz = {qz} * {qz}
    xy = {qx} * {qy}
    xz = {qx} * {qz}
    yz = {qy} * {qz}
    wx = {qw} * {qx}
    wy = {qw} * {qy}
    wz = {qw} * {qz}
    r31 = 2.0 * (xz - wy)
    r32 = 2.0 * (yz + wx)
    r33 = 1.0 - 2.0 * (xx + yy)
    {K}0 = (1.0 - 2.0 * (yy + zz)) * {u} + 2.0 * ((xy - wz) * {v} + (xz + wy) * {w})
    {K}1 = 2.0 * ((xy + wz) * {u} + (yz - wx) * {w}) + (1.0 - 2.0 * (xx + zz)) * {v}
    {K}2 = r31 * {u} + r32 * {v} + r33 * {w}
    {K}3 = -0.5 * ({qx} * {p} + {qy} * {q} + {qz} * {r})
    {K}4 = 0.5 * ({qw} * {p} + {qy} * {r} - {qz} * {q})
    {K}5 = 0.5 * ({qw} * {q} + {qz} * {p} - {qx} * {r})
    {K}6 = 0.5 * ({qw} * {r} + {qx} * {q} - {qy} * {p})
    {K}7 = {r} * {v} - {q} * {w} - {KTM} * {u} - {G} * r31
    {K}8 = {p} * {w} - {r} * {u} - {KTM} * {v} - {G} * r32
    {K}9 = {q} * {u} - {p} * {v} + (fz * {MINV} - {KTM} * {w}) - {G} * r33
    {K}10 = (tx - {KR} * {p} + {CX} * {q} * {r}) * {AX}
    {K}11 = (ty - {KR} * {q} + {CY} * {r} * {p}) * {AY}
    {K}12 = (tz - {KR} * {r} + {CZ} * {p} * {q}) * {AZ}
"""
_STATE = ("qw", "qx", "qy", "qz", "u", "v", "w", "p", "q", "r")


def _stage_inputs(prev: str, hname: str) -> str:
    """Stage state s + h K_prev for the rotational and velocity states (3 .. 12)."""
    return "".join(f"    s{n} = {n} + {hname} * {prev}{i}\n" for i, n in enumerate(_STATE, 3))


def _fused_source(consts: dict) -> str:
    src = ["def step(s, h, tau, a1, a2, a3, a4, w1, w2, w3, w4, k1, k2, k3, k4):\n",
           "    x, y, z, qw, qx, qy, qz, u, v, w, p, q, r = s\n",
           "    xt = h / tau\n",
           "    rh2 = 1.0 - 0.5 * xt\n",
           "    rh3 = 1.0 - 0.5 * xt + 0.25 * xt * xt\n",
           "    rh4 = 1.0 - xt + 0.5 * xt * xt - 0.25 * xt * xt * xt\n",
           "    rhn = 1.0 - xt + xt * xt * (0.5 - xt * (1.0 / 6.0 - xt / 24.0))\n",
           "    e1, e2, e3, e4 = a1 - w1, a2 - w2, a3 - w3, a4 - w4\n",
           "    hh = 0.5 * h\n"]
    plain = dict(zip(_STATE, _STATE))
    staged = {n: "s" + n for n in _STATE}
    src.append(_STAGE.format(K="A", b="a", **plain, **consts))
    for K, prev, hname, rho in (("B", "A", "hh", "rh2"), ("C", "B", "hh", "rh3"),
                                ("E", "C", "h", "rh4")):
        src.append(f"    b1, b2, b3, b4 = w1 + e1 * {rho}, w2 + e2 * {rho}, "
                   f"w3 + e3 * {rho}, w4 + e4 * {rho}\n")
        src.append(_stage_inputs(prev, hname))
        src.append(_STAGE.format(K=K, b="b", **staged, **consts))
    src.append("""
    h6 = h / 6.0
    qw += h6 * (A3 + 2.0 * (B3 + C3) + E3)
    qx += h6 * (A4 + 2.0 * (B4 + C4) + E4)
    qy += h6 * (A5 + 2.0 * (B5 + C5) + E5)
    qz += h6 * (A6 + 2.0 * (B6 + C6) + E6)
    n = 1.0 / sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    return ((x + h6 * (A0 + 2.0 * (B0 + C0) + E0),
             y + h6 * (A1 + 2.0 * (B1 + C1) + E1),
             z + h6 * (A2 + 2.0 * (B2 + C2) + E2),
             qw * n, qx * n, qy * n, qz * n,
             u + h6 * (A7 + 2.0 * (B7 + C7) + E7),
             v + h6 * (A8 + 2.0 * (B8 + C8) + E8),
             w + h6 * (A9 + 2.0 * (B9 + C9) + E9),
             p + h6 * (A10 + 2.0 * (B10 + C10) + E10),
             q + h6 * (A11 + 2.0 * (B11 + C11) + E11),
             r + h6 * (A12 + 2.0 * (B12 + C12) + E12)),
            (w1 + e1 * rhn, w2 + e2 * rhn, w3 + e3 * rhn, w4 + e4 * rhn))
""")
    return "".join(src)


def make_fused_step(af: Airframe):
    """`make_full_step` for r_g = 0 and a diagonal inertia (the principal-axes derivative),
    fused into one function; None for other airframes (use `make_full_step`)."""
    if af.r_g != (0.0, 0.0, 0.0) or not af.ixy == af.ixz == af.iyz == 0.0:
        return None
    consts = {"L": af.l, "D": af.d, "G": af.g, "MINV": 1.0 / af.m, "KTM": af.k_t * (1.0 / af.m),
              "KR": af.k_r, "AX": 1.0 / af.ixx, "AY": 1.0 / af.iyy, "AZ": 1.0 / af.izz,
              "CX": af.iyy - af.izz, "CY": af.izz - af.ixx, "CZ": af.ixx - af.iyy}
    # as literals (LOAD_CONST in the loop), in parentheses (a negative one stays one term)
    src = _fused_source({k: f"({float(v)!r})" for k, v in consts.items()})
    ns = {"sqrt": _sqrt}
    exec(compile(src, f"<rk4 fused step {af.m} kg>", "exec"), ns)
    return ns["step"]
