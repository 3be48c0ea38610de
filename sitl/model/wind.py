"""The air the vehicle flies in: steady wind, discrete 1-cos gusts and Dryden turbulence,
as one wind velocity [m/s] at the vehicle. The model's drag acts on the air-relative
velocity (`sitl.model.dynamics`, ``wind=True``); still air leaves the model on its
still-air step, bit for bit.

- Steady: SIM_WIND_SPD [m/s] from SIM_WIND_DIR [deg] (where the wind comes FROM, as a
  weather report and ArduPilot's SIM_WIND_DIR), tilted by SIM_WIND_DIR_Z [deg] (> 0: the
  air rises).
- Gusts: the discrete gust of MIL-F-8785C (3.7.2.2), v = A/2 (1 - cos(pi t / t_m)) up to
  t_m, then A held, then the same shape back down: here in sim time, t_m = d_m / V.
- Turbulence: the Dryden spectra of MIL-F-8785C (3.7.2.1) / MIL-HDBK-1797, low altitude
  (h in ft, 10 <= h <= 1000): L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2,
  sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4; above 1000 ft
  the isotropic values of 1000 ft (L = 1000 ft, sigma = 0.1 W20), L growing linearly to
  1750 ft at 2000 ft. W20 [m/s] (wind speed at 20 ft: light 7.7, moderate 15.4, severe
  23.1) is SIM_WIND_TURB. The frozen field is swept past the vehicle at its airspeed V
  (floored at ``wind.airspeed_min``): longitudinal u along the horizontal air-relative
  velocity, lateral v to its right, w down.

Discretisation: exact for the spectra (a step of the vehicle's path ds = V dt):
longitudinal, the first-order Gauss-Markov x <- a x + sqrt(1 - a^2) n with a = exp(-ds/L);
lateral and vertical, Phi(W) = sigma^2 L/pi (1 + 3 L^2 W^2)/(1 + L^2 W^2)^2 as two equal
first-order lags in series, y = sigma/sqrt(2) (sqrt(3) x1 + (1 - sqrt(3)) x2), stepped with
the exact transition matrix and the exact noise covariance Q = P - F P F^T of the stationary
P = [[1, 1/2], [1/2, 1/2]]. Seeded (``wind.seed`` + vehicle seed), plain floats; the
random stream is the wind's own, so turbulence never shifts the sensors' noise.
"""
from __future__ import annotations

import math
import random

FT = 0.3048                 # [m] per ft
_H_MIN, _H_LOW, _H_MED = 10.0 * FT, 1000.0 * FT, 2000.0 * FT  # [m] Dryden altitude bands
_L_MED = 1750.0 * FT        # [m] medium/high altitude scale length
_S3 = math.sqrt(3.0)
_DEG = math.pi / 180.0


def dryden_scales(h_m: float, w20: float) -> tuple[float, float, float, float]:
    """(L_u = L_v [m], L_w [m], sigma_u = sigma_v [m/s], sigma_w [m/s]) at height h_m [m]
    above ground for the intensity W20 [m/s] (module doc)."""
    h = max(h_m, _H_MIN)
    sw = 0.1 * w20
    if h <= _H_LOW:
        hf = h / FT
        c = 0.177 + 0.000823 * hf
        return h / c ** 1.2, h, sw / c ** 0.4, sw
    if h >= _H_MED:
        return _L_MED, _L_MED, sw, sw
    lm = _H_LOW + (_L_MED - _H_LOW) * (h - _H_LOW) / (_H_MED - _H_LOW)
    return lm, lm, sw, sw


class Dryden:
    """The three turbulence components in their own axes (u along the airspeed, v right,
    w down), unit variance states; `step` scales them by the current sigmas."""

    def __init__(self, rng: random.Random):
        self._g = rng.gauss
        self.reset()

    def reset(self) -> None:
        # stationary start: each state drawn from its stationary distribution
        g = self._g
        self.xu = g(0.0, 1.0)
        self.xv1, self.xv2 = self._draw2()
        self.xw1, self.xw2 = self._draw2()

    def _draw2(self) -> tuple[float, float]:
        # P = [[1, .5], [.5, .5]] = L L^T with L = [[1, 0], [.5, .5]]
        n1, n2 = self._g(0.0, 1.0), self._g(0.0, 1.0)
        return n1, 0.5 * n1 + 0.5 * n2

    @staticmethod
    def _second(x1: float, x2: float, d: float, n1: float, n2: float):
        """One exact step of the two-lag pair over d = ds / L."""
        e = math.exp(-d)
        y1 = e * x1
        y2 = e * (d * x1 + x2)
        # F = e [[1, 0], [d, 1]];  Q = P - F P F^T
        e2 = e * e
        q11 = 1.0 - e2
        q12 = 0.5 - e2 * (d + 0.5)
        q22 = 0.5 - e2 * (d * d + d + 0.5)
        l11 = math.sqrt(q11) if q11 > 0.0 else 0.0
        l21 = q12 / l11 if l11 > 0.0 else 0.0
        r = q22 - l21 * l21
        l22 = math.sqrt(r) if r > 0.0 else 0.0
        return y1 + l11 * n1, y2 + l21 * n1 + l22 * n2

    def step(self, ds: float, l_uv: float, l_w: float, s_uv: float, s_w: float):
        """Advance by the path length ds [m]; return (u, v, w) [m/s]."""
        g = self._g
        a = math.exp(-ds / l_uv)
        self.xu = a * self.xu + math.sqrt(1.0 - a * a) * g(0.0, 1.0)
        self.xv1, self.xv2 = self._second(self.xv1, self.xv2, ds / l_uv, g(0.0, 1.0),
                                          g(0.0, 1.0))
        self.xw1, self.xw2 = self._second(self.xw1, self.xw2, ds / l_w, g(0.0, 1.0),
                                          g(0.0, 1.0))
        k = 1.0 / math.sqrt(2.0)
        return (s_uv * self.xu,
                s_uv * k * (_S3 * self.xv1 + (1.0 - _S3) * self.xv2),
                s_w * k * (_S3 * self.xw1 + (1.0 - _S3) * self.xw2))


class Wind:
    """Wind at the vehicle. Configure with `set_steady` / `set_turbulence` / `gust`;
    `step` once per physics step while `on`. Frames: NED [m/s] (the velocity of the air)."""

    def __init__(self, seed: int = 0, airspeed_min: float = 1.0):
        self.rng = random.Random(0x57494E44 + int(seed))   # "WIND"
        self.airspeed_min = float(airspeed_min)    # [m/s] Dryden's V floor (hover)
        self.steady_ned = (0.0, 0.0, 0.0)          # [m/s]
        self.w20 = 0.0                             # [m/s] turbulence intensity W20
        self.gusts: list[tuple] = []   # (t0 [us], rise [s], hold [s], amp_ned [m/s])
        self.turb_ned = (0.0, 0.0, 0.0)            # [m/s] last turbulence sample
        self.wind_ned = (0.0, 0.0, 0.0)            # [m/s] total, last step
        self.on = False                            # anything but still air (step it)
        self._off_next = False
        self._dryden = Dryden(self.rng)

    # --- settings
    def set_steady(self, speed: float, dir_from_deg: float, dir_z_deg: float = 0.0) -> None:
        """speed [m/s] from dir_from_deg [deg, clockwise from north], rising at dir_z_deg."""
        h = speed * math.cos(dir_z_deg * _DEG)
        to = (dir_from_deg + 180.0) * _DEG
        self.steady_ned = (h * math.cos(to), h * math.sin(to), -speed * math.sin(dir_z_deg * _DEG))
        self._update_on()

    def set_turbulence(self, w20: float) -> None:
        """Dryden intensity W20 [m/s] (0: none)."""
        if w20 > 0.0 and self.w20 <= 0.0:
            self._dryden.reset()
        self.w20 = float(w20)
        self._update_on()

    def gust(self, t_us: int | None, amp_ned, rise_s: float, hold_s: float = 0.0) -> None:
        """A 1-cos gust from t_us [us] (None: from the next step): up to amp_ned [m/s]
        over rise_s [s], held hold_s, and down again over rise_s."""
        t_us = -1 if t_us is None else t_us
        self.gusts.append((int(t_us), float(rise_s), float(hold_s),
                           tuple(float(a) for a in amp_ned)))
        self.on = True

    def _update_on(self) -> None:
        active = bool(self.gusts) or self.w20 > 0.0 or any(self.steady_ned)
        if not active:
            self.turb_ned = (0.0, 0.0, 0.0)
        # on stays True for one more step when all stops, so that step pushes still air
        self._off_next = self.on and not active
        self.on = active or self.on

    # --- the step
    def _gust_ned(self, t_us: int) -> tuple[float, float, float]:
        gn = ge = gd = 0.0
        keep = []
        started = False
        for g in self.gusts:
            t0, rise, hold, (an, ae, ad) = g
            if t0 < 0:          # started "now" by a parameter: now is this step
                t0 = t_us
                g = (t0, rise, hold, (an, ae, ad))
                started = True
            t = (t_us - t0) * 1e-6
            if t < 0.0:
                keep.append(g)
                continue
            if t < rise:
                f = 0.5 * (1.0 - math.cos(math.pi * t / rise))
            elif t < rise + hold:
                f = 1.0
            elif t < 2.0 * rise + hold:
                f = 0.5 * (1.0 + math.cos(math.pi * (t - rise - hold) / rise))
            else:
                continue    # over
            keep.append(g)
            gn, ge, gd = gn + f * an, ge + f * ae, gd + f * ad
        if started or len(keep) != len(self.gusts):
            self.gusts = keep
            self._update_on()
        return gn, ge, gd

    def step(self, t_us: int, dt: float, st) -> tuple[float, float, float]:
        """The wind [m/s] NED at sim time t_us [us] over the next step of dt [s], for the
        vehicle state ``st`` (a `VehicleState`: height -pos_ned[2] [m] above the ground
        plane, v_ned [m/s])."""
        # the velocity (computed on demand by the state) only for the turbulence
        return self.sample(t_us, dt, -st.pos_ned[2],
                           st.v_ned if self.w20 > 0.0 else (0.0, 0.0, 0.0))

    def sample(self, t_us: int, dt: float, height_m: float, v_ned) -> tuple[float, float, float]:
        """`step` for a vehicle at height_m [m] moving at v_ned [m/s] NED."""
        sn, se, sd = self.steady_ned
        if self.gusts:
            gn, ge, gd = self._gust_ned(t_us)
            sn, se, sd = sn + gn, se + ge, sd + gd
        if self.w20 > 0.0:
            an, ae = v_ned[0] - sn, v_ned[1] - se      # air-relative, horizontal
            vh = math.sqrt(an * an + ae * ae)
            ad = v_ned[2] - sd
            va = math.sqrt(vh * vh + ad * ad)
            if va < self.airspeed_min:
                va = self.airspeed_min
            l_uv, l_w, s_uv, s_w = dryden_scales(height_m, self.w20)
            u, v, w = self._dryden.step(va * dt, l_uv, l_w, s_uv, s_w)
            # turbulence axes: u along the horizontal airspeed (north when there is none)
            cx, cy = (an / vh, ae / vh) if vh > 1e-6 else (1.0, 0.0)
            self.turb_ned = tn = (cx * u - cy * v, cy * u + cx * v, w)
            sn, se, sd = sn + tn[0], se + tn[1], sd + tn[2]
        self.wind_ned = (sn, se, sd)
        if self._off_next:      # the step after everything stopped pushed still air
            self.on = self._off_next = False
        return self.wind_ned


_WIND_PARAMS = ("SIM_WIND_SPD", "SIM_WIND_DIR", "SIM_WIND_DIR_Z", "SIM_WIND_TURB")


def wind_from_params(params, sec: dict, seed: int) -> Wind:
    """A `Wind` following the SIM_WIND_* parameters of ``params`` (a ParamStore: changes
    apply from the next step), with the ``wind:`` config section ``sec``."""
    w = Wind(int(sec.get("seed", 0)) + int(seed), float(sec.get("airspeed_min", 1.0)))

    def on_param(name: str, value) -> None:
        if name == "SIM_WIND_G_SPD" and value > 0.0:
            to = math.radians(params["SIM_WIND_G_DIR"] + 180.0)
            w.gust(None, (value * math.cos(to), value * math.sin(to), 0.0),
                   params["SIM_WIND_G_RISE"], params["SIM_WIND_G_HOLD"])
        elif name in _WIND_PARAMS:
            w.set_steady(params["SIM_WIND_SPD"], params["SIM_WIND_DIR"],
                         params["SIM_WIND_DIR_Z"])
            w.set_turbulence(params["SIM_WIND_TURB"])

    on_param("SIM_WIND_SPD", None)
    params.subscribe(on_param)
    for i, g in enumerate(sec.get("gusts") or ()):
        if (not isinstance(g, (list, tuple)) or len(g) != 5
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                           and math.isfinite(x) for x in g)
                or g[0] < 0 or g[1] < 0 or g[3] <= 0 or g[4] < 0):
            raise ValueError(f"wind.gusts[{i}]: expected [t_s >= 0, speed >= 0, from_deg, "
                             f"rise_s > 0, hold_s >= 0], got {g!r}")
        to = math.radians(g[2] + 180.0)
        w.gust(int(round(g[0] * 1e6)), (g[1] * math.cos(to), g[1] * math.sin(to), 0.0),
               float(g[3]), float(g[4]))
    return w
