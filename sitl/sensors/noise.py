"""Seeded white noise for the samples one reader takes (`sitl.sensors.suite`), and the
optional noise on the state messages (``sensors.noise_on_state``). One `random.Random` per
reader so runs are reproducible (seed = sensors.seed + vehicle seed); every call draws
from that one stream, so the order of the calls is part of the result. The white noise of
the samples (`SensorNoise.n3`, `n1`) is a standard-normal stream seeded from it and drawn
by numpy in blocks (issue 17: ~1300 draws per sim second; `random.gauss` was 6 % of the
emulator's instructions). The slow errors (bias walk, drift, the GPS fix) are the
vehicle's `sitl.sensors.models.SensorModels`.
"""
from __future__ import annotations

import math
import random


def _vec3(value, key: str) -> tuple[float, float, float]:
    if (not isinstance(value, (list, tuple)) or len(value) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                       and math.isfinite(v) for v in value)):
        raise ValueError(f"sensors.{key}: expected a list of 3 finite numbers, got {value!r}")
    return (float(value[0]), float(value[1]), float(value[2]))


def _normals(rng: random.Random, block: int = 4096):
    """Standard normal draws, seeded from ``rng``, made ``block`` at a time by numpy (a
    draw costs an iterator step instead of a `random.gauss` call)."""
    import numpy as np
    gen = np.random.default_rng(rng.getrandbits(64))
    while True:
        yield from gen.standard_normal(block).tolist()


class SensorNoise:
    """Noise source. All methods return new tuples; units as their inputs."""

    def __init__(self, sec: dict, seed: int = 0):
        self.enabled = bool(sec.get("noise", True))
        self.on_state = bool(sec.get("noise_on_state", False))
        self.rng = random.Random(int(sec.get("seed", 0)) + int(seed))
        self._z = _normals(self.rng)
        on = 1.0 if self.enabled else 0.0
        self.gps_h_sd = on * float(sec.get("gps_noise_h", 0.0))
        self.gps_v_sd = on * float(sec.get("gps_noise_v", 0.0))
        self.gps_vel_sd = on * float(sec.get("gps_noise_vel", 0.0))
        self.att_sd = on * float(sec.get("attitude_noise", 0.0))
        z = (0.0, 0.0, 0.0)
        self.gps_bias = tuple(on * b for b in _vec3(sec.get("gps_bias_ned", z), "gps_bias_ned"))

    def n3(self, v, sd: float, bias=(0.0, 0.0, 0.0)):
        """v + bias + white noise of std dev sd per axis."""
        if sd <= 0.0:
            return (v[0] + bias[0], v[1] + bias[1], v[2] + bias[2])
        z = self._z
        return (v[0] + bias[0] + sd * next(z), v[1] + bias[1] + sd * next(z),
                v[2] + bias[2] + sd * next(z))

    def n1(self, x: float, sd: float) -> float:
        return x + sd * next(self._z) if sd > 0.0 else x

    def gps_offset_ned(self):
        """Position error [m] NED (bias + noise) of the state messages' noise."""
        g = self.rng.gauss
        h, v = self.gps_h_sd, self.gps_v_sd
        b = self.gps_bias
        return (b[0] + (g(0.0, h) if h > 0 else 0.0), b[1] + (g(0.0, h) if h > 0 else 0.0),
                b[2] + (g(0.0, v) if v > 0 else 0.0))

    def gps_vel(self, v_ned):
        """[m/s] NED."""
        return self.n3(v_ned, self.gps_vel_sd)

    def euler(self, e):
        """[rad] roll, pitch, yaw (yaw wrapped to [-pi, pi))."""
        r, p, y = self.n3(e, self.att_sd)
        return (r, p, (y + math.pi) % (2.0 * math.pi) - math.pi)
