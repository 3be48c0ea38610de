"""Allocation with the estimated motor effectiveness (CTL_FTC_MODE 3):
f = (B diag(lam_hat))^-1 u, with the saturation priorities of `sitl.control.allocation`
(roll/pitch first, collective next, yaw last).

The allocation is done in *delivered* thrust g_i = lam_hat_i f_i, where motor i can give at
most lam_hat_i f_max, then f_i = g_i / lam_hat_i. With every lam_hat_i = 1 it is the healthy
allocator exactly. lam_hat comes from `sitl.control.diagnosis.MotorEstimator` (read each
call, never the applied Lambda); it is floored at LAM_MIN so a motor believed lost asks
for no infinite thrust (below the hover-with-yaw bound mode 3 flies the rotor-loss
controller instead).
"""
from __future__ import annotations

from sitl.control.allocation import (SAT_PITCH_NEG, SAT_PITCH_POS, SAT_ROLL_NEG, SAT_ROLL_POS,
                                     SAT_YAW_NEG, SAT_YAW_POS, Allocator)
from sitl.model.frames import torque_frd_to_flu

LAM_MIN = 0.1     # [1] floor of lam_hat in the division


class LamAllocator(Allocator):
    """`Allocator` with per-motor effectiveness: the estimator's lam_hat list (1..4), read
    on every call (the estimator updates it in place)."""

    def __init__(self, mixer, f_max: float, l: float, d: float, est) -> None:
        """est: the `sitl.control.diagnosis.MotorEstimator` (lam_hat, FD_LAM_THR)."""
        super().__init__(mixer, f_max, l, d)
        self.est = est
        self.lam = est.lam
        self._base = None             # the position loop's own limits (gains, N, N)

    def limit_position_loop(self, pos) -> None:
        """Tell the position loop (`PositionController`, at its rate) the collective the
        motors can give with every axis held, 4 min(lam_hat) f_max [N]; while a motor is
        degraded the horizontal thrust margin is dropped, so altitude comes first and
        speed yields (the weak airframe cannot always keep both)."""
        if self._base is None or pos.gains is not self._base[0]:
            self._base = (pos.gains, pos.thr_max, pos.thr_xy_margin)
        _, thr_max, margin = self._base
        lam_min = min(self.lam)
        if lam_min >= self.est.gains.thr:
            pos.thr_max, pos.thr_xy_margin = thr_max, margin
            return
        t = 4.0 * max(lam_min, LAM_MIN) * self.f_max
        pos.thr_max = t if t < thr_max else thr_max
        pos.thr_xy_margin = 0.0

    def allocate(self, u_f, tx_frd, ty_frd, tz_frd):
        """u_f [N] collective along -z_FRD; t*_frd [N m]. Returns (f1..f4) [N].
        Unrolled per motor (hot path, every rate-loop step in mode 3)."""
        tp, tq, tr = torque_frd_to_flu(tx_frd, ty_frd, tz_frd)
        fm, cf, p1, p2, p3, p4, q1, q2, q3, q4, r1, r2, r3, r4 = self._k
        l1, l2, l3, l4 = self.lam
        l1 = l1 if l1 > LAM_MIN else LAM_MIN
        l2 = l2 if l2 > LAM_MIN else LAM_MIN
        l3 = l3 if l3 > LAM_MIN else LAM_MIN
        l4 = l4 if l4 > LAM_MIN else LAM_MIN
        m1, m2, m3, m4 = l1 * fm, l2 * fm, l3 * fm, l4 * fm     # [N] deliverable
        a1 = p1 * tp + q1 * tq
        a2 = p2 * tp + q2 * tq
        a3 = p3 * tp + q3 * tq
        a4 = p4 * tp + q4 * tq
        # 1. roll/pitch: the largest k <= 1 with a collective that fits every motor:
        #    k (a_j - a_lo) <= m_j for all j
        lo = a1
        if a2 < lo:
            lo = a2
        if a3 < lo:
            lo = a3
        if a4 < lo:
            lo = a4
        k = 1.0
        s = a1 - lo
        if k * s > m1:
            k = m1 / s
        s = a2 - lo
        if k * s > m2:
            k = m2 / s
        s = a3 - lo
        if k * s > m3:
            k = m3 / s
        s = a4 - lo
        if k * s > m4:
            k = m4 / s
        sat = 0
        if k < 1.0:
            a1 *= k
            a2 *= k
            a3 *= k
            a4 *= k
            lo *= k
            sat = ((SAT_ROLL_POS if tx_frd > 0 else SAT_ROLL_NEG) if tx_frd else 0) | \
                  ((SAT_PITCH_POS if ty_frd > 0 else SAT_PITCH_NEG) if ty_frd else 0)
        self.rp_scale = k
        # 2. collective, shifted into what roll/pitch leave free on every motor
        c = cf * u_f
        top = m1 - a1
        if m2 - a2 < top:
            top = m2 - a2
        if m3 - a3 < top:
            top = m3 - a3
        if m4 - a4 < top:
            top = m4 - a4
        if c > top:
            c = top
        if c < -lo:
            c = -lo
        b1, b2, b3, b4 = c + a1, c + a2, c + a3, c + a4
        # 3. yaw: the largest fraction that keeps every motor in [0, m_j]
        y1, y2, y3, y4 = r1 * tr, r2 * tr, r3 * tr, r4 * tr
        k = 1.0
        if y1 > 0.0:
            if b1 + k * y1 > m1:
                k = (m1 - b1) / y1
        elif y1 < 0.0 and b1 + k * y1 < 0.0:
            k = -b1 / y1
        if y2 > 0.0:
            if b2 + k * y2 > m2:
                k = (m2 - b2) / y2
        elif y2 < 0.0 and b2 + k * y2 < 0.0:
            k = -b2 / y2
        if y3 > 0.0:
            if b3 + k * y3 > m3:
                k = (m3 - b3) / y3
        elif y3 < 0.0 and b3 + k * y3 < 0.0:
            k = -b3 / y3
        if y4 > 0.0:
            if b4 + k * y4 > m4:
                k = (m4 - b4) / y4
        elif y4 < 0.0 and b4 + k * y4 < 0.0:
            k = -b4 / y4
        if k < 1.0:
            if k < 0.0:
                k = 0.0
            sat |= (SAT_YAW_POS if tz_frd > 0 else SAT_YAW_NEG)
        self.yaw_scale = k
        self.sat = sat
        # 4. commanded = delivered / lam_hat, clamped to [0, f_max]
        f1 = (b1 + k * y1) / l1
        f2 = (b2 + k * y2) / l2
        f3 = (b3 + k * y3) / l3
        f4 = (b4 + k * y4) / l4
        f1 = fm if f1 > fm else (0.0 if f1 < 0.0 else f1)
        f2 = fm if f2 > fm else (0.0 if f2 < 0.0 else f2)
        f3 = fm if f3 > fm else (0.0 if f3 < 0.0 else f3)
        f4 = fm if f4 > fm else (0.0 if f4 < 0.0 else f4)
        out = (f1, f2, f3, f4)
        self.f = out
        return out
