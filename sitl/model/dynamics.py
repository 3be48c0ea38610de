"""State derivatives of the paper's quadrotor: the full model (eq. 46, Fossen form with a
CG offset and a full inertia tensor) and the simplified model (eq. 52, completed).

Each model's equations are written ONCE, here, as Python source text (`Equations`). From
that text come the reference derivative (`compile_deriv`, for tests, read-outs and the
numpy batch) and the fused RK4 step of the single-vehicle hot path (`sitl.model.rk4`),
so the two cannot drift apart; tests/test_model_fused.py checks them bit for bit. The
airframe's constants are literals in the text, and the thrust moments come from the one
motor table (`airframe.propulsion_source`).

Frames: inertial N-W-Up, body F-L-U. The text uses only + - * / (and the sin/cos/tan/sqrt
it is compiled with), so the same code runs on plain floats and on numpy arrays.

Full model. With M_cg the moment about the CG, the Fossen system
``M_RB nu_dot + C_RB(nu) nu = tau`` (I_o = I_g - m S(r_g)^2) is solved block-wise:

    omega_dot = I_g^-1 (M_cg - omega x I_g omega)
    v_dot     = F / m - omega x (v + omega x r_g) + r_g x omega_dot

where F is the total force (thrust + gravity + drag) and
M_cg = sum d_j x f_j + sum q_j - k_r omega - r_g x (thrust + drag); gravity, acting at the
CG, has no moment about it (its moment about O_B, r_g x F_g, is part of tau_o). Terms of
a CG offset or a product of inertia that is zero are left out of the text, so the usual
vehicle (r_g = 0, principal axes) runs Euler's equations with nothing extra.
"""
from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass

from sitl.model.airframe import Airframe, inverse3, propulsion_source

# Order of the rigid-body state of the full model.
FULL_STATE = ("x", "y", "z", "qw", "qx", "qy", "qz", "u", "v", "w", "p", "q", "r")
# Order of the state of the simplified model (inertial velocity, Euler angles).
SIMPLE_STATE = ("x", "y", "z", "xd", "yd", "zd", "phi", "theta", "psi", "p", "q", "r")
# Inputs of a derivative besides the state: total thrust [N] along +z_B and the
# propulsion moments about O_B [N m], F-L-U.
THRUST = ("fz", "tx", "ty", "tz")
# The wind velocity [m/s] N-W-Up, inputs of the models built with ``wind=True`` (after
# THRUST): the drag acts on the air-relative velocity, v - wind. Constant over a step.
WIND = ("vwx", "vwy", "vwz")
FUNCS = {"sin": math.sin, "cos": math.cos, "tan": math.tan, "sqrt": math.sqrt}


@dataclass(frozen=True)
class Equations:
    """One model as source text. ``body``: statements reading the state entries ``args``
    (the tail of ``state``) and fz, tx, ty, tz, assigning the rate of each state entry n
    to ``d_n``; ``post``: statements applied to the state after each step (renormalise,
    wrap); ``thrust``: expressions of (fz, tx, ty, tz) of the rotor thrusts f1..f4 [N]."""

    name: str
    state: tuple[str, ...]
    args: tuple[str, ...]
    body: str
    post: str
    thrust: tuple[str, ...]
    inputs: tuple[str, ...] = ()   # further inputs after THRUST (``WIND``), held per step


def rename(text: str, names: dict[str, str]) -> str:
    """``text`` with every identifier in ``names`` replaced (whole words only)."""
    return re.sub(r"\b[A-Za-z_]\w*\b", lambda m: names.get(m.group(0), m.group(0)), text)


def identifiers(text: str) -> set[str]:
    """The names a piece of source text uses."""
    return set(re.findall(r"\b[A-Za-z_]\w*\b", text))


def _lit(c: float) -> str:
    """A constant as a literal (exact: repr round-trips), parenthesised to stay one term."""
    return f"({float(c)!r})"


def full_equations(af: Airframe, general: bool = False, wind: bool = False) -> Equations:
    """The full model (eq. 46) for ``af``: quaternion (w, x, y, z) rotating body F-L-U
    into N-W-Up; u, v, w [m/s] body velocity of O_B; p, q, r [rad/s] body rates; position
    rates of O_B in N-W-Up. ``general`` keeps the zero CG and product terms (tests).
    ``wind``: the linear drag acts on the air-relative velocity (the inputs ``WIND``,
    rotated into the body: vwu, vwv, vww); without it the text is the still-air model's,
    so still air steps exactly as before."""
    def terms(*pairs) -> str:
        """' + c * ...' for each (constant c, text with {} for c) unless c is zero."""
        return "".join(t.format(_lit(c)) for c, t in pairs if general or c != 0.0)

    xg, yg, zg = af.r_g
    (_, j12, j13), (_, _, j23), _ = af.inertia
    if not general and j12 == j13 == j23 == 0.0:
        inv = ((1.0 / af.ixx, 0.0, 0.0), (0.0, 1.0 / af.iyy, 0.0), (0.0, 0.0, 1.0 / af.izz))
    else:
        inv = inverse3(af.inertia)
    kt, kr, g, m_inv = _lit(af.k_t), _lit(af.k_r), _lit(af.g), _lit(1.0 / af.m)
    ktm = _lit(af.k_t * (1.0 / af.m))
    cg = general or any(c != 0.0 for c in af.r_g)
    # the velocity the drag acts on (air-relative with wind)
    ua, va, wa = ("(u - vwu)", "(v - vwv)", "(w - vww)") if wind else ("u", "v", "w")
    body = [
        # R = body -> inertial from the unit quaternion; its third row tilts gravity.
        "xx = qx * qx", "yy = qy * qy", "zz = qz * qz", "xy = qx * qy", "xz = qx * qz",
        "yz = qy * qz", "wx = qw * qx", "wy = qw * qy", "wz = qw * qz",
        "r31 = 2.0 * (xz - wy)", "r32 = 2.0 * (yz + wx)", "r33 = 1.0 - 2.0 * (xx + yy)",
        *(() if not wind else (   # R^T wind: the wind in body axes
            "vwu = (1.0 - 2.0 * (yy + zz)) * vwx + 2.0 * ((xy + wz) * vwy + (xz - wy) * vwz)",
            "vwv = 2.0 * ((xy - wz) * vwx + (yz + wx) * vwz) + (1.0 - 2.0 * (xx + zz)) * vwy",
            "vww = 2.0 * ((xz + wy) * vwx + (yz - wx) * vwy) + r33 * vwz")),
        "d_x = (1.0 - 2.0 * (yy + zz)) * u + 2.0 * ((xy - wz) * v + (xz + wy) * w)",
        "d_y = 2.0 * ((xy + wz) * u + (yz - wx) * w) + (1.0 - 2.0 * (xx + zz)) * v",
        "d_z = r31 * u + r32 * v + r33 * w",
        "d_qw = -0.5 * (qx * p + qy * q + qz * r)",
        "d_qx = 0.5 * (qw * p + qy * r - qz * q)",
        "d_qy = 0.5 * (qw * q + qz * p - qx * r)",
        "d_qz = 0.5 * (qw * r + qx * q - qy * p)",
    ]
    if cg:  # non-gravity force in the body frame: thrust along +z_B and linear drag
        body += [f"fx = -{kt} * {ua}", f"fy = -{kt} * {va}", f"fzb = fz - {kt} * {wa}"]
    # M_cg - omega x I_g omega, about x, y, z (the cross-coupling through I_g written out)
    c = (f"tx - {kr} * p + {_lit(af.iyy - af.izz)} * q * r"
         + terms((j12, " + {} * p * r"), (j13, " - {} * p * q"), (j23, " + {} * (r * r - q * q)"),
                 (yg, " - {} * fzb"), (zg, " + {} * fy")),
         f"ty - {kr} * q + {_lit(af.izz - af.ixx)} * r * p"
         + terms((j23, " + {} * p * q"), (j12, " - {} * q * r"), (j13, " + {} * (p * p - r * r)"),
                 (zg, " - {} * fx"), (xg, " + {} * fzb")),
         f"tz - {kr} * r + {_lit(af.ixx - af.iyy)} * p * q"
         + terms((j13, " + {} * q * r"), (j23, " - {} * p * r"), (j12, " + {} * (q * q - p * p)"),
                 (xg, " - {} * fy"), (yg, " + {} * fx")))
    # omega_dot = I_g^-1 (...): one term per rate in principal axes
    rows = [[(k, v) for k, v in enumerate(row) if general or v != 0.0] for row in inv]
    if all(len(row) == 1 for row in rows):
        rot = [f"d_{n} = ({c[k]}) * {_lit(v)}" for n, ((k, v),) in zip("pqr", rows)]
    else:
        rot = [f"c{k} = {c[k]}" for k in range(3)]
        rot += [f"d_{n} = " + " + ".join(f"{_lit(v)} * c{k}" for k, v in row)
                for n, row in zip("pqr", rows)]
    # velocity of the CG, body frame
    vc = ("u", "v", "w")
    if cg:
        body += ["vcx = u" + terms((zg, " + q * {}"), (yg, " - r * {}")),
                 "vcy = v" + terms((xg, " + r * {}"), (zg, " - p * {}")),
                 "vcz = w" + terms((yg, " + p * {}"), (xg, " - q * {}"))]
        vc = ("vcx", "vcy", "vcz")
    vx, vy, vz = vc
    lin = [f"d_u = r * {vy} - q * {vz} - {ktm} * {ua} - {g} * r31"
           + terms((yg, " + {} * d_r"), (zg, " - {} * d_q")),
           f"d_v = p * {vz} - r * {vx} - {ktm} * {va} - {g} * r32"
           + terms((zg, " + {} * d_p"), (xg, " - {} * d_r")),
           f"d_w = q * {vx} - p * {vy} + (fz * {m_inv} - {ktm} * {wa}) - {g} * r33"
           + terms((xg, " + {} * d_q"), (yg, " - {} * d_p"))]
    # with a CG offset the velocity rates use the angular accelerations: those first;
    # else velocity first (the order measured ~1.5 % faster in the fused step)
    body += rot + lin if cg else lin + rot
    post = ["n = 1.0 / sqrt(qw * qw + qx * qx + qy * qy + qz * qz)",
            "qw = qw * n", "qx = qx * n", "qy = qy * n", "qz = qz * n"]
    name = ("full" if not general else "full-general") + ("-wind" if wind else "")
    return Equations(name, FULL_STATE, FULL_STATE[3:], "\n".join(body), "\n".join(post),
                     propulsion_source(af.l, af.d), WIND if wind else ())


def simplified_equations(af: Airframe, wind: bool = False) -> Equations:
    """The paper's eq. 52 with the missing x_ddot and q_dot (MODEL.md correction 8) and
    the Euler kinematics of eq. 12: inertial N-W-Up position [m] and velocity [m/s],
    Euler angles (R = Rz Ry Rx) [rad], body rates [rad/s]. Assumes r_g = 0 and a diagonal
    inertia (those entries are ignored); psi is wrapped to [-pi, pi) after each step.
    ``wind``: drag on the air-relative velocity (inputs ``WIND``, N-W-Up)."""
    m, g, kt, kr = _lit(af.m), _lit(af.g), _lit(af.k_t), _lit(af.k_r)
    xa, ya, za = ("(xd - vwx)", "(yd - vwy)", "(zd - vwz)") if wind else ("xd", "yd", "zd")
    ixx, iyy, izz = _lit(af.ixx), _lit(af.iyy), _lit(af.izz)
    body = [
        "sf = sin(phi)", "cf = cos(phi)", "st = sin(theta)", "ct = cos(theta)",
        "sp = sin(psi)", "cp = cos(psi)", "tt = tan(theta)",
        "d_x = xd", "d_y = yd", "d_z = zd",
        f"d_xd = ((cf * st * cp + sf * sp) * fz - {kt} * {xa}) / {m}",
        f"d_yd = ((cf * st * sp - cp * sf) * fz - {kt} * {ya}) / {m}",
        f"d_zd = ((ct * cf) * fz - {m} * {g} - {kt} * {za}) / {m}",
        "d_phi = p + q * sf * tt + r * cf * tt",
        "d_theta = q * cf - r * sf",
        "d_psi = (q * sf + r * cf) / ct",
        f"d_p = (-{kr} * p - q * r * ({izz} - {iyy}) + tx) / {ixx}",
        f"d_q = (-{kr} * q - p * r * ({ixx} - {izz}) + ty) / {iyy}",
        f"d_r = (-{kr} * r - p * q * ({iyy} - {ixx}) + tz) / {izz}",
    ]
    post = f"psi = (psi + {_lit(math.pi)}) % {_lit(2.0 * math.pi)} - {_lit(math.pi)}"
    return Equations("simplified" + ("-wind" if wind else ""), SIMPLE_STATE, SIMPLE_STATE,
                     "\n".join(body), post, propulsion_source(af.l, af.d),
                     WIND if wind else ())


def _indent(text: str) -> str:
    return "".join(f"    {line}\n" for line in text.splitlines())


def build(src: str, name: str, label: str, **funcs):
    """Compile ``src`` (defining ``name``) with sin/cos/tan/sqrt (or ``funcs``) in scope."""
    ns = {**FUNCS, **funcs}
    exec(compile(src, f"<{label}>", "exec"), ns)
    return ns[name]


@functools.lru_cache(maxsize=64)
def compile_deriv(eq: Equations, **funcs):
    """``deriv(*args, fz, tx, ty, tz, *inputs)`` -> the rates of ``eq.state`` (the
    reference derivative). ``funcs`` replace sin/cos/tan (e.g. numpy's, for arrays)."""
    src = (f"def deriv({', '.join(eq.args + THRUST + eq.inputs)}):\n" + _indent(eq.body)
           + f"    return ({', '.join('d_' + n for n in eq.state)})\n")
    return build(src, "deriv", f"{eq.name} derivative", **funcs)


@functools.lru_cache(maxsize=64)
def compile_propulsion(eq: Equations):
    """``prop(f1, f2, f3, f4)`` -> (fz [N], tx, ty, tz [N m]) from the motor table."""
    return build(f"def prop(f1, f2, f3, f4):\n    return ({', '.join(eq.thrust)})\n", "prop",
                 f"{eq.name} propulsion")


def post_targets(eq: Equations) -> tuple[str, ...]:
    """The state entries ``eq.post`` assigns, in state order."""
    assigned = {line.split("=")[0].strip() for line in eq.post.splitlines()}
    return tuple(n for n in eq.state if n in assigned)


@functools.lru_cache(maxsize=64)
def compile_post(eq: Equations, **funcs):
    """``post(*state)`` -> the new values of the `post_targets` entries after the
    end-of-step statements (the others are unchanged)."""
    return build(f"def post({', '.join(eq.state)}):\n" + _indent(eq.post)
                 + f"    return ({', '.join(post_targets(eq))},)\n", "post",
                 f"{eq.name} post-step", **funcs)


def make_full_deriv(af: Airframe, general: bool = False):
    """Return ``deriv(qw, qx, qy, qz, u, v, w, p, q, r, fz, tx, ty, tz)`` giving
    (xd, yd, zd, qwd, qxd, qyd, qzd, ud, vd, wd, pd, qd, rd) of the full model (units and
    frames: `full_equations`). Zero CG and product terms are dropped unless ``general``
    (tests compare the two)."""
    return compile_deriv(full_equations(af, general))


def make_simplified_deriv(af: Airframe, sin=math.sin, cos=math.cos, tan=math.tan):
    """Return ``deriv(x, y, z, xd, yd, zd, phi, theta, psi, p, q, r, fz, tx, ty, tz)``
    giving the rates of SIMPLE_STATE (`simplified_equations`)."""
    return compile_deriv(simplified_equations(af), sin=sin, cos=cos, tan=tan)
