"""Control allocation: f = B^-1 [u_f, tau_p, tau_q, tau_r] (MODEL.md, FLU torques), then
saturation with priorities roll/pitch first, collective next, yaw last; every output in
[0, f_max].

B^-1 is taken from the model's `Mixer` (one motor table for physics and control): its
columns are read once by allocating unit inputs. Torques arrive in FRD from the rate loop
and are converted by `sitl.model.frames.torque_frd_to_flu` (the only frame conversion).
"""
from __future__ import annotations

from sitl.model.frames import torque_frd_to_flu
from sitl.model.mixer import Mixer

# saturation flags (bits) reported for the rate loop's anti-windup, per FRD axis
SAT_ROLL_POS, SAT_ROLL_NEG = 1, 2
SAT_PITCH_POS, SAT_PITCH_NEG = 4, 8
SAT_YAW_POS, SAT_YAW_NEG = 16, 32


class Allocator:
    """Maps collective thrust [N] and FRD torques [N m] to four motor thrusts [N].

    After each call: ``yaw_scale`` (fraction of the yaw torque delivered, 1 = all),
    ``rp_scale`` (same for roll/pitch), ``sat`` (flags above), ``f`` (the outputs).
    """

    def __init__(self, mixer: Mixer, f_max: float, l: float, d: float) -> None:
        self.f_max = f_max
        cols = [mixer.allocate(*u) for u in ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0),
                                             (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))]
        cf = cols[0]
        if max(cf) - min(cf) > 1e-12:
            raise ValueError("allocation assumes every motor carries an equal share of u_f")
        self.cf = cf[0]
        (self.p1, self.p2, self.p3, self.p4) = cols[1]   # per unit FLU roll torque
        (self.q1, self.q2, self.q3, self.q4) = cols[2]   # per unit FLU pitch torque
        (self.r1, self.r2, self.r3, self.r4) = cols[3]   # per unit FLU yaw torque
        # largest torque per axis (normalised torque 1 means this) [N m]
        self.tau_max_roll = l * f_max
        self.tau_max_pitch = l * f_max
        self.tau_max_yaw = 2.0 * d * f_max
        self.yaw_scale = 1.0
        self.rp_scale = 1.0
        self.sat = 0
        self.f = (0.0, 0.0, 0.0, 0.0)
        # the constants above in one tuple: one unpack per call instead of 14 look-ups
        self._k = (f_max, self.cf, self.p1, self.p2, self.p3, self.p4, self.q1, self.q2,
                   self.q3, self.q4, self.r1, self.r2, self.r3, self.r4)

    def allocate(self, u_f: float, tx_frd: float, ty_frd: float, tz_frd: float
                 ) -> tuple[float, float, float, float]:
        """u_f [N] collective along -z_FRD (= +z_FLU); t*_frd [N m]. Returns (f1..f4) [N]."""
        tp, tq, tr = torque_frd_to_flu(tx_frd, ty_frd, tz_frd)
        fm, cf, p1, p2, p3, p4, q1, q2, q3, q4, r1, r2, r3, r4 = self._k
        # 1. roll/pitch differential; scaled down (direction kept) if its span exceeds f_max
        a1 = p1 * tp + q1 * tq
        a2 = p2 * tp + q2 * tq
        a3 = p3 * tp + q3 * tq
        a4 = p4 * tp + q4 * tq
        # max() and min() of the four, unrolled (same comparisons, same result with NaN)
        hi = lo = a1
        if a2 > hi:
            hi = a2
        if a3 > hi:
            hi = a3
        if a4 > hi:
            hi = a4
        if a2 < lo:
            lo = a2
        if a3 < lo:
            lo = a3
        if a4 < lo:
            lo = a4
        sat = 0
        k = 1.0
        if hi - lo > fm:
            k = fm / (hi - lo)
            a1 *= k
            a2 *= k
            a3 *= k
            a4 *= k
            hi *= k
            lo *= k
            sat = ((SAT_ROLL_POS if tx_frd > 0 else SAT_ROLL_NEG) if tx_frd else 0) | \
                  ((SAT_PITCH_POS if ty_frd > 0 else SAT_PITCH_NEG) if ty_frd else 0)
        self.rp_scale = k
        # 2. collective: shifted (equal on all motors) into what roll/pitch leave free
        c = cf * u_f
        if c > fm - hi:
            c = fm - hi
        if c < -lo:
            c = -lo
        b1 = c + a1
        b2 = c + a2
        b3 = c + a3
        b4 = c + a4
        # 3. yaw: the largest fraction of the demand that keeps every motor in [0, f_max]
        y1 = r1 * tr
        y2 = r2 * tr
        y3 = r3 * tr
        y4 = r4 * tr
        k = 1.0
        # per motor: the fraction of its yaw share that fits (unrolled: hot path)
        if y1 > 0.0:
            if b1 + k * y1 > fm:
                k = (fm - b1) / y1
        elif y1 < 0.0 and b1 + k * y1 < 0.0:
            k = -b1 / y1
        if y2 > 0.0:
            if b2 + k * y2 > fm:
                k = (fm - b2) / y2
        elif y2 < 0.0 and b2 + k * y2 < 0.0:
            k = -b2 / y2
        if y3 > 0.0:
            if b3 + k * y3 > fm:
                k = (fm - b3) / y3
        elif y3 < 0.0 and b3 + k * y3 < 0.0:
            k = -b3 / y3
        if y4 > 0.0:
            if b4 + k * y4 > fm:
                k = (fm - b4) / y4
        elif y4 < 0.0 and b4 + k * y4 < 0.0:
            k = -b4 / y4
        if k < 1.0:
            if k < 0.0:
                k = 0.0
            sat |= (SAT_YAW_POS if tz_frd > 0 else SAT_YAW_NEG)
        self.yaw_scale = k
        self.sat = sat
        f1 = b1 + k * y1
        f2 = b2 + k * y2
        f3 = b3 + k * y3
        f4 = b4 + k * y4
        # 4. clamp away rounding
        f1 = fm if f1 > fm else (0.0 if f1 < 0.0 else f1)
        f2 = fm if f2 > fm else (0.0 if f2 < 0.0 else f2)
        f3 = fm if f3 > fm else (0.0 if f3 < 0.0 else f3)
        f4 = fm if f4 > fm else (0.0 if f4 < 0.0 else f4)
        out = (f1, f2, f3, f4)
        self.f = out
        return out
