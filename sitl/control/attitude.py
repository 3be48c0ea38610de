"""Attitude loop (PX4 mc_att_control structure): quaternion error with tilt priority —
the reduced attitude (thrust direction) is corrected first, yaw blended in with weight
MC_YAW_P / MC_ROLL_P — then a P law to a body-rate setpoint, yaw-rate feed-forward, rate
limits. Also the thrust-vector -> attitude setpoint conversion.

Quaternions are (w, x, y, z), rotating body FRD into local NED. Plain floats throughout.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from sitl.model.frames import euler_to_quat as quat_from_euler  # noqa: F401 (re-export: ZYX Euler -> quaternion)


def qmul(aw, ax, ay, az, bw, bx, by, bz):
    """Hamilton product a*b."""
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def dcm_to_quat(r00, r01, r02, r10, r11, r12, r20, r21, r22):
    """Rotation matrix (rows) -> unit quaternion (w >= 0), Shepperd's method."""
    tr = r00 + r11 + r22
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        w, x, y, z = 0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s
    elif r00 > r11 and r00 > r22:
        s = math.sqrt(1.0 + r00 - r11 - r22) * 2.0
        w, x, y, z = (r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s
    elif r11 > r22:
        s = math.sqrt(1.0 + r11 - r00 - r22) * 2.0
        w, x, y, z = (r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s
    else:
        s = math.sqrt(1.0 + r22 - r00 - r11) * 2.0
        w, x, y, z = (r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    return w, x, y, z


def yaw_of(qw, qx, qy, qz) -> float:
    """Heading [rad] of an FRD->NED quaternion (ZYX Euler yaw)."""
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def thrust_to_attitude(tn, te, td, yaw):
    """Thrust vector (NED, pointing where the thrust pushes, i.e. up: td < 0) [N] and yaw
    [rad] -> (qw, qx, qy, qz, collective [N]). Body z (FRD, down) is opposite to thrust;
    body x is chosen in the plane of the yaw heading (PX4 bodyzToAttitude)."""
    n = math.sqrt(tn * tn + te * te + td * td)
    if n < 1e-9:
        bz0, bz1, bz2 = 0.0, 0.0, 1.0
    else:
        bz0, bz1, bz2 = -tn / n, -te / n, -td / n
    yc0, yc1 = -math.sin(yaw), math.cos(yaw)          # y axis of the heading frame
    # body_x = y_C x body_z
    bx0 = yc1 * bz2
    bx1 = -yc0 * bz2
    bx2 = yc0 * bz1 - yc1 * bz0
    if bz2 < 0.0:          # upside-down thrust: keep x pointing along the heading
        bx0, bx1, bx2 = -bx0, -bx1, -bx2
    m = math.sqrt(bx0 * bx0 + bx1 * bx1 + bx2 * bx2)
    if m < 1e-9:
        bx0, bx1, bx2 = 0.0, 0.0, 1.0
    else:
        bx0, bx1, bx2 = bx0 / m, bx1 / m, bx2 / m
    # body_y = body_z x body_x
    by0 = bz1 * bx2 - bz2 * bx1
    by1 = bz2 * bx0 - bz0 * bx2
    by2 = bz0 * bx1 - bz1 * bx0
    w, x, y, z = dcm_to_quat(bx0, by0, bz0, bx1, by1, bz1, bx2, by2, bz2)
    return w, x, y, z, n


@dataclass(frozen=True)
class AttitudeGains:
    """Attitude P gains and rate-setpoint limits, FRD axes (roll, pitch, yaw). Built from
    the parameters by `sitl.control.controller`."""
    kp: tuple[float, float, float]         # [1/s] rate setpoint per rad of error
    rate_max: tuple[float, float, float]   # [rad/s] rate setpoint limits


class AttitudeController:
    """q, q_sp -> body-rate setpoint FRD [rad/s]. The gains are a required
    `AttitudeGains` (no built-in numbers); `set_gains` replaces them."""

    def __init__(self, gains: AttitudeGains) -> None:
        self.set_gains(gains)

    def set_gains(self, gains: AttitudeGains) -> None:
        self.gains = gains
        self.kp_roll, self.kp_pitch, self.kp_yaw = gains.kp
        self.rate_max = gains.rate_max

    def update(self, qw, qx, qy, qz, dw, dx, dy, dz, yawspeed_ff: float = 0.0):
        """Current q and setpoint qd (FRD->NED); yawspeed_ff [rad/s] about NED down.
        Returns (p_sp, q_sp, r_sp) [rad/s] FRD."""
        # body z axes in NED: third column of R(q)
        ez0 = 2.0 * (qx * qz + qw * qy)
        ez1 = 2.0 * (qy * qz - qw * qx)
        ez2 = 1.0 - 2.0 * (qx * qx + qy * qy)
        fz0 = 2.0 * (dx * dz + dw * dy)
        fz1 = 2.0 * (dy * dz - dw * dx)
        fz2 = 1.0 - 2.0 * (dx * dx + dy * dy)
        # shortest rotation taking ez onto fz (in NED), then applied to q: reduced setpoint
        c0 = ez1 * fz2 - ez2 * fz1
        c1 = ez2 * fz0 - ez0 * fz2
        c2 = ez0 * fz1 - ez1 * fz0
        rw = 1.0 + ez0 * fz0 + ez1 * fz1 + ez2 * fz2
        nr = math.sqrt(rw * rw + c0 * c0 + c1 * c1 + c2 * c2)
        if nr < 1e-6 or abs(c0 / nr) > 1.0 - 1e-5 or abs(c1 / nr) > 1.0 - 1e-5:
            rdw, rdx, rdy, rdz = dw, dx, dy, dz      # 180 deg tilt error: no reduced form
        else:
            rdw, rdx, rdy, rdz = qmul(rw / nr, c0 / nr, c1 / nr, c2 / nr, qw, qx, qy, qz)
        # the remaining yaw rotation qmix = rd^-1 * qd, applied with weight yaw_w
        mw, mx, my, mz = qmul(rdw, -rdx, -rdy, -rdz, dw, dx, dy, dz)
        if mw < 0.0:
            mw, mz = -mw, -mz
        mw = 1.0 if mw > 1.0 else (-1.0 if mw < -1.0 else mw)
        mz = 1.0 if mz > 1.0 else (-1.0 if mz < -1.0 else mz)
        yaw_w = self.kp_yaw / self.kp_roll if self.kp_roll > 0.0 else 1.0
        if yaw_w > 1.0:
            yaw_w = 1.0
        yw, yz = math.cos(yaw_w * math.acos(mw)), math.sin(yaw_w * math.asin(mz))
        tw, tx, ty, tz = qmul(rdw, rdx, rdy, rdz, yw, 0.0, 0.0, yz)
        # error quaternion in the body frame: qe = q^-1 * qd
        ew, ex, ey, ez = qmul(qw, -qx, -qy, -qz, tw, tx, ty, tz)
        s = 2.0 if ew >= 0.0 else -2.0
        p_sp = s * ex * self.kp_roll
        q_sp = s * ey * self.kp_pitch
        r_sp = s * ez * self.kp_yaw
        if yawspeed_ff:
            # NED down axis expressed in the body frame: third row of R(q)
            p_sp += 2.0 * (qx * qz - qw * qy) * yawspeed_ff
            q_sp += 2.0 * (qy * qz + qw * qx) * yawspeed_ff
            r_sp += (1.0 - 2.0 * (qx * qx + qy * qy)) * yawspeed_ff
        m0, m1, m2 = self.rate_max
        p_sp = m0 if p_sp > m0 else (-m0 if p_sp < -m0 else p_sp)
        q_sp = m1 if q_sp > m1 else (-m1 if q_sp < -m1 else q_sp)
        r_sp = m2 if r_sp > m2 else (-m2 if r_sp < -m2 else r_sp)
        return p_sp, q_sp, r_sp
