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
        """u_f [N] collective along -z_FRD; t*_frd [N m]. Returns (f1..f4) [N]."""
        tp, tq, tr = torque_frd_to_flu(tx_frd, ty_frd, tz_frd)
        fm, cf, p1, p2, p3, p4, q1, q2, q3, q4, r1, r2, r3, r4 = self._k
        l1, l2, l3, l4 = (x if x > LAM_MIN else LAM_MIN for x in self.lam)
        m = (l1 * fm, l2 * fm, l3 * fm, l4 * fm)      # [N] deliverable per motor
        a = [p1 * tp + q1 * tq, p2 * tp + q2 * tq, p3 * tp + q3 * tq, p4 * tp + q4 * tq]
        # 1. roll/pitch: the largest k <= 1 with a collective c that fits every motor:
        #    k (a_j - a_lo) <= m_j for all j
        lo = min(a)
        k = 1.0
        for j in range(4):
            span = a[j] - lo
            if span > 0.0 and k * span > m[j]:
                k = m[j] / span
        sat = 0
        if k < 1.0:
            a = [x * k for x in a]
            lo *= k
            sat = ((SAT_ROLL_POS if tx_frd > 0 else SAT_ROLL_NEG) if tx_frd else 0) | \
                  ((SAT_PITCH_POS if ty_frd > 0 else SAT_PITCH_NEG) if ty_frd else 0)
        self.rp_scale = k
        # 2. collective, shifted into what roll/pitch leave free on every motor
        c = cf * u_f
        top = min(m[j] - a[j] for j in range(4))
        if c > top:
            c = top
        if c < -lo:
            c = -lo
        b = [c + x for x in a]
        # 3. yaw: the largest fraction that keeps every motor in [0, m_j]
        y = (r1 * tr, r2 * tr, r3 * tr, r4 * tr)
        k = 1.0
        for j in range(4):
            yj = y[j]
            if yj > 0.0:
                if b[j] + k * yj > m[j]:
                    k = (m[j] - b[j]) / yj
            elif yj < 0.0 and b[j] + k * yj < 0.0:
                k = -b[j] / yj
        if k < 1.0:
            if k < 0.0:
                k = 0.0
            sat |= (SAT_YAW_POS if tz_frd > 0 else SAT_YAW_NEG)
        self.yaw_scale = k
        self.sat = sat
        out = []
        for j, lj in enumerate((l1, l2, l3, l4)):
            f = (b[j] + k * y[j]) / lj
            out.append(fm if f > fm else (0.0 if f < 0.0 else f))
        out = (out[0], out[1], out[2], out[3])
        self.f = out
        return out
