"""State derivatives of the paper's quadrotor: the full model (eq. 46, Fossen form with a
CG offset and a full inertia tensor) and the simplified model (eq. 52, completed).

Frames: inertial N-W-Up, body F-L-U. The derivative functions use only + - * / (and the
sin/cos/tan passed in), so the same code runs on plain floats (single vehicle) and on numpy
arrays (`sitl.model.batch`, tests).

Full model. With M_cg the moment about the CG, the Fossen system
``M_RB nu_dot + C_RB(nu) nu = tau`` (I_o = I_g - m S(r_g)^2) is solved block-wise:

    omega_dot = I_g^-1 (M_cg - omega x I_g omega)
    v_dot     = F / m - omega x (v + omega x r_g) + r_g x omega_dot

where F is the total force (thrust + gravity + drag) and
M_cg = sum d_j x f_j + sum q_j - k_r omega - r_g x (thrust + drag); gravity, acting at the
CG, has no moment about it (its moment about O_B, r_g x F_g, is part of tau_o).
"""
from __future__ import annotations

import math

from sitl.model.airframe import Airframe, inverse3

# Order of the rigid-body state of the full model.
FULL_STATE = ("x", "y", "z", "qw", "qx", "qy", "qz", "u", "v", "w", "p", "q", "r")
# Order of the state of the simplified model (inertial velocity, Euler angles).
SIMPLE_STATE = ("x", "y", "z", "xd", "yd", "zd", "phi", "theta", "psi", "p", "q", "r")


def propulsion(af: Airframe, f1, f2, f3, f4):
    """Total thrust along +z_B [N] and moments about O_B [N m] (F-L-U) of four rotor
    thrusts: tau_p = l (f4 - f2), tau_q = l (f3 - f1), tau_r = d (f1 - f2 + f3 - f4)
    (eq. 48/49, from d_j x f_j and the spin directions of the motor table)."""
    l, d = af.l, af.d
    return (f1 + f2 + f3 + f4, l * (f4 - f2), l * (f3 - f1), d * (f1 - f2 + f3 - f4))


def make_full_deriv(af: Airframe, general: bool = False):
    """Return ``deriv(qw, qx, qy, qz, u, v, w, p, q, r, fz, tx, ty, tz)`` giving
    (xd, yd, zd, qwd, qxd, qyd, qzd, ud, vd, wd, pd, qd, rd) of the full model.

    quaternion (w, x, y, z) rotates body F-L-U into inertial N-W-Up; u, v, w [m/s] body
    velocity of O_B; p, q, r [rad/s] body rates; fz [N] total thrust; tx, ty, tz [N m]
    propulsion moments about O_B. Position rates are of O_B in N-W-Up.

    With r_g = 0 and a diagonal inertia the same equations lose their zero terms; that
    specialisation is used unless ``general`` (tests compare the two).
    """
    if not general and af.r_g == (0.0, 0.0, 0.0) and af.ixy == af.ixz == af.iyz == 0.0:
        return _make_principal_deriv(af)
    m_inv = 1.0 / af.m
    g = af.g
    kt = af.k_t
    kr = af.k_r
    kt_m = kt * m_inv
    xg, yg, zg = af.r_g
    (j11, j12, j13), (j21, j22, j23), (j31, j32, j33) = af.inertia
    (i11, i12, i13), (i21, i22, i23), (i31, i32, i33) = inverse3(af.inertia)

    def deriv(qw, qx, qy, qz, u, v, w, p, q, r, fz, tx, ty, tz):
        # R = body -> inertial, from the unit quaternion.
        xx = qx * qx
        yy = qy * qy
        zz = qz * qz
        xy = qx * qy
        xz = qx * qz
        yz = qy * qz
        wx = qw * qx
        wy = qw * qy
        wz = qw * qz
        r11 = 1.0 - 2.0 * (yy + zz)
        r12 = 2.0 * (xy - wz)
        r13 = 2.0 * (xz + wy)
        r21 = 2.0 * (xy + wz)
        r22 = 1.0 - 2.0 * (xx + zz)
        r23 = 2.0 * (yz - wx)
        r31 = 2.0 * (xz - wy)
        r32 = 2.0 * (yz + wx)
        r33 = 1.0 - 2.0 * (xx + yy)
        # Non-gravity force in the body frame: thrust along +z_B and linear drag.
        fx = -kt * u
        fy = -kt * v
        fzb = fz - kt * w
        # Moment about the CG.
        mx = tx - kr * p - (yg * fzb - zg * fy)
        my = ty - kr * q - (zg * fx - xg * fzb)
        mz = tz - kr * r - (xg * fy - yg * fx)
        hx = j11 * p + j12 * q + j13 * r
        hy = j21 * p + j22 * q + j23 * r
        hz = j31 * p + j32 * q + j33 * r
        cx = mx - (q * hz - r * hy)
        cy = my - (r * hx - p * hz)
        cz = mz - (p * hy - q * hx)
        pd = i11 * cx + i12 * cy + i13 * cz
        qd = i21 * cx + i22 * cy + i23 * cz
        rd = i31 * cx + i32 * cy + i33 * cz
        # Velocity of the CG, body frame.
        vcx = u + q * zg - r * yg
        vcy = v + r * xg - p * zg
        vcz = w + p * yg - q * xg
        ud = -kt_m * u - g * r31 - (q * vcz - r * vcy) + (yg * rd - zg * qd)
        vd = -kt_m * v - g * r32 - (r * vcx - p * vcz) + (zg * pd - xg * rd)
        wd = fzb * m_inv - g * r33 - (p * vcy - q * vcx) + (xg * qd - yg * pd)
        return (r11 * u + r12 * v + r13 * w,
                r21 * u + r22 * v + r23 * w,
                r31 * u + r32 * v + r33 * w,
                -0.5 * (qx * p + qy * q + qz * r),
                0.5 * (qw * p + qy * r - qz * q),
                0.5 * (qw * q + qz * p - qx * r),
                0.5 * (qw * r + qx * q - qy * p),
                ud, vd, wd, pd, qd, rd)

    return deriv


def _make_principal_deriv(af: Airframe):
    """`make_full_deriv` for r_g = 0 and I = diag(Ixx, Iyy, Izz): the CG is O_B and
    Euler's equations are in principal axes."""
    m_inv = 1.0 / af.m
    g = af.g
    kt_m = af.k_t * m_inv
    kr = af.k_r
    ax, ay, az = 1.0 / af.ixx, 1.0 / af.iyy, 1.0 / af.izz
    cx, cy, cz = af.iyy - af.izz, af.izz - af.ixx, af.ixx - af.iyy

    def deriv(qw, qx, qy, qz, u, v, w, p, q, r, fz, tx, ty, tz):
        xx = qx * qx
        yy = qy * qy
        zz = qz * qz
        xy = qx * qy
        xz = qx * qz
        yz = qy * qz
        wx = qw * qx
        wy = qw * qy
        wz = qw * qz
        r31 = 2.0 * (xz - wy)
        r32 = 2.0 * (yz + wx)
        r33 = 1.0 - 2.0 * (xx + yy)
        return ((1.0 - 2.0 * (yy + zz)) * u + 2.0 * ((xy - wz) * v + (xz + wy) * w),
                2.0 * ((xy + wz) * u + (yz - wx) * w) + (1.0 - 2.0 * (xx + zz)) * v,
                r31 * u + r32 * v + r33 * w,
                -0.5 * (qx * p + qy * q + qz * r),
                0.5 * (qw * p + qy * r - qz * q),
                0.5 * (qw * q + qz * p - qx * r),
                0.5 * (qw * r + qx * q - qy * p),
                r * v - q * w - kt_m * u - g * r31,
                p * w - r * u - kt_m * v - g * r32,
                q * u - p * v + (fz * m_inv - kt_m * w) - g * r33,
                (tx - kr * p + cx * q * r) * ax,
                (ty - kr * q + cy * r * p) * ay,
                (tz - kr * r + cz * p * q) * az)

    return deriv


def make_simplified_deriv(af: Airframe, sin=math.sin, cos=math.cos, tan=math.tan):
    """Return ``deriv(x, y, z, xd, yd, zd, phi, theta, psi, p, q, r, fz, tx, ty, tz)``
    giving the rates of SIMPLE_STATE: the paper's eq. 52 with the missing x_ddot and q_dot
    (MODEL.md correction 8) and the Euler kinematics of eq. 12.

    Inertial N-W-Up position [m] and velocity [m/s]; Euler angles (R = Rz Ry Rx) [rad];
    body rates [rad/s]. Assumes r_g = 0 and a diagonal inertia (those entries are ignored).
    """
    m = af.m
    g = af.g
    kt = af.k_t
    kr = af.k_r
    ixx, iyy, izz = af.ixx, af.iyy, af.izz

    def deriv(x, y, z, xd, yd, zd, phi, theta, psi, p, q, r, fz, tx, ty, tz):
        sf, cf = sin(phi), cos(phi)
        st, ct = sin(theta), cos(theta)
        sp, cp = sin(psi), cos(psi)
        tt = tan(theta)
        return (xd, yd, zd,
                ((cf * st * cp + sf * sp) * fz - kt * xd) / m,
                ((cf * st * sp - cp * sf) * fz - kt * yd) / m,
                ((ct * cf) * fz - m * g - kt * zd) / m,
                p + q * sf * tt + r * cf * tt,
                q * cf - r * sf,
                (q * sf + r * cf) / ct,
                (-kr * p - q * r * (izz - iyy) + tx) / ixx,
                (-kr * q - p * r * (ixx - izz) + ty) / iyy,
                (-kr * r - p * q * (iyy - ixx) + tz) / izz)

    return deriv
