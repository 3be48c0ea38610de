"""Body-rate loop (PX4 mc_rate_control structure): PID on the FRD body rates with
feed-forward, integrator limit and anti-windup from the allocation's saturation flags.

Output: normalised torques in [-1, 1] about the FRD axes (1 = the largest torque the
airframe can make about that axis), as PX4's rate controller produces them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

_I_FADE = 1.0 / math.radians(400.0) ** 2   # PX4 fades integration out at large rate errors

_Axes = tuple[float, float, float]


@dataclass(frozen=True)
class RateGains:
    """Gains and limits of the three rate PIDs, per FRD axis (roll, pitch, yaw), already
    multiplied by MC_*RATE_K. Built from the parameters by `sitl.control.controller`."""
    kp: _Axes      # [1/(rad/s)] normalised torque per rate error
    ki: _Axes      # [1/rad]
    kd: _Axes      # [s/rad] on the measured rate
    kff: _Axes     # [1/(rad/s)] feed-forward of the rate setpoint
    ilim: _Axes    # [1] integrator limit (normalised torque)


class RateController:
    """Three decoupled PIDs. The gains are a required `RateGains` (no built-in numbers);
    `set_gains` replaces them at run time, the integrators are kept."""

    def __init__(self, gains: RateGains) -> None:
        self.set_gains(gains)
        self.reset()

    def set_gains(self, gains: RateGains) -> None:
        """New gains and limits (not on the hot path)."""
        self.gains = gains
        (self._kp0, self._kp1, self._kp2) = gains.kp
        (self._ki0, self._ki1, self._ki2) = gains.ki
        (self._kd0, self._kd1, self._kd2) = gains.kd
        (self._kf0, self._kf1, self._kf2) = gains.kff
        (self._il0, self._il1, self._il2) = gains.ilim
        # what `update` reads, in one tuple (one unpack instead of 15 look-ups per step)
        self._k = (self._kp0, self._kp1, self._kp2, self._kd0, self._kd1, self._kd2,
                   self._kf0, self._kf1, self._kf2)

    def reset(self) -> None:
        """Clear integrators and the derivative memory (on the ground, at arming)."""
        self.i0 = self.i1 = self.i2 = 0.0
        self._w0 = self._w1 = self._w2 = 0.0

    def update(self, sp0: float, sp1: float, sp2: float, w0: float, w1: float, w2: float,
               dt: float, sat: int, integrate: bool) -> tuple[float, float, float]:
        """One step. sp*/w*: setpoint and measured FRD rates [rad/s]; dt [s];
        sat: saturation bit flags from the allocation (bit 2k: axis k saturated positive,
        bit 2k+1: negative) to stop the integrator winding further into the limit.
        Returns the normalised torque (roll, pitch, yaw)."""
        e0 = sp0 - w0
        e1 = sp1 - w1
        e2 = sp2 - w2
        inv = 1.0 / dt
        kp0, kp1, kp2, kd0, kd1, kd2, kf0, kf1, kf2 = self._k
        u0 = kp0 * e0 + self.i0 - kd0 * (w0 - self._w0) * inv + kf0 * sp0
        u1 = kp1 * e1 + self.i1 - kd1 * (w1 - self._w1) * inv + kf1 * sp1
        u2 = kp2 * e2 + self.i2 - kd2 * (w2 - self._w2) * inv + kf2 * sp2
        self._w0 = w0
        self._w1 = w1
        self._w2 = w2
        if integrate:
            if not ((sat & 1 and e0 > 0.0) or (sat & 2 and e0 < 0.0)):
                f = 1.0 - e0 * e0 * _I_FADE
                if f > 0.0:
                    i = self.i0 + f * self._ki0 * e0 * dt
                    lim = self._il0
                    self.i0 = lim if i > lim else (-lim if i < -lim else i)
            if not ((sat & 4 and e1 > 0.0) or (sat & 8 and e1 < 0.0)):
                f = 1.0 - e1 * e1 * _I_FADE
                if f > 0.0:
                    i = self.i1 + f * self._ki1 * e1 * dt
                    lim = self._il1
                    self.i1 = lim if i > lim else (-lim if i < -lim else i)
            if not ((sat & 16 and e2 > 0.0) or (sat & 32 and e2 < 0.0)):
                f = 1.0 - e2 * e2 * _I_FADE
                if f > 0.0:
                    i = self.i2 + f * self._ki2 * e2 * dt
                    lim = self._il2
                    self.i2 = lim if i > lim else (-lim if i < -lim else i)
        return u0, u1, u2
