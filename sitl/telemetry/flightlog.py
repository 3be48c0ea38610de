"""Ground-truth flight log: one CSV row per sample of sim time.

Columns (NED/FRD, SI units; see `COLUMNS`): sim time [s], mode, armed, landed state,
position, velocity, quaternion (FRD->NED, w first), Euler angles, body rates, geodetic
position, per motor i = 1..4 the commanded thrust, the actual thrust and lambda_i, and
``touchdown_speed``: the worst vertical speed at ground contact as the model saw it
since the vehicle was last in the air (`VehicleView.touchdown_speed`; 0 in flight). The
velocity columns cannot give it: the contact clamps the velocity within one physics
step, between two rows. Then the true wind at the vehicle, ``wind_n, wind_e, wind_d``
[m/s] NED (`VehicleView.wind_ned`; 0 in still air).
Floats are written with 15 significant digits (``%.15g``: clean decimals, 1e-15 relative;
three times cheaper than ``repr``), so two runs with the same trajectory write
byte-identical files.
Also an ``events.csv`` beside it: one row per vehicle event (the STATUSTEXT stream).
"""
from __future__ import annotations

import csv
from pathlib import Path

from sitl.api import VehicleView
from sitl.telemetry.logfile import LogFile

COLUMNS = (
    "t_s", "mode", "armed", "landed_state",
    "n", "e", "d", "vn", "ve", "vd",
    "qw", "qx", "qy", "qz", "roll", "pitch", "yaw", "p", "q", "r",
    "lat", "lon", "alt", "on_ground",
    "f_cmd1", "f_cmd2", "f_cmd3", "f_cmd4",
    "f_act1", "f_act2", "f_act3", "f_act4",
    "lam1", "lam2", "lam3", "lam4", "touchdown_speed",
    "wind_n", "wind_e", "wind_d",
)
# one row: t_s (15 digits), mode, armed, landed_state, 19 floats, on_ground, 16 floats
_ROW = ("%.15g,%s,%d,%d," + ",".join(["%.15g"] * 19) + ",%d," + ",".join(["%.15g"] * 16)
        + "\n")
UNITS = {
    "t_s": "s", "n": "m", "e": "m", "d": "m", "vn": "m/s", "ve": "m/s", "vd": "m/s",
    "roll": "rad", "pitch": "rad", "yaw": "rad", "p": "rad/s", "q": "rad/s", "r": "rad/s",
    "lat": "deg", "lon": "deg", "alt": "m AMSL",
    **{f"f_cmd{i}": "N" for i in range(1, 5)}, **{f"f_act{i}": "N" for i in range(1, 5)},
    "touchdown_speed": "m/s", "wind_n": "m/s", "wind_e": "m/s", "wind_d": "m/s",
}


class TruthCsv(LogFile):
    """Writes ``vehicle.state`` (a `sitl.api.VehicleState`) and the mode on each
    `sample()`; ``vehicle`` is read through `sitl.api.VehicleView` only."""

    def __init__(self, path: str | Path, vehicle: VehicleView):
        self.path = Path(path)
        self.vehicle = vehicle
        self._f = open(self.path, "w", buffering=1 << 16, newline="")
        self._f.write(",".join(COLUMNS) + "\n")
        self.rows = 0

    def sample(self) -> None:
        v = self.vehicle
        s = v.state
        self._f.write(_ROW % ((s.t_us / 1e6, v.mode.name, int(v.armed), int(v.landed_state))
                              + s.pos_ned + s.v_ned + s.q_frd_ned + s.euler + s.omega_frd
                              + (s.lat_deg, s.lon_deg, s.alt_amsl, int(s.on_ground))
                              + s.f_cmd + s.f_actual + s.lam + (v.touchdown_speed,)
                              + v.wind_ned))
        self.rows += 1


class EventCsv(LogFile):
    """One row per `sitl.api.Event`: t_s, severity, kind, text."""

    def __init__(self, path: str | Path):
        self._f = open(path, "w", newline="")
        self._w = csv.writer(self._f)
        self._w.writerow(("t_s", "severity", "kind", "text"))

    def __call__(self, ev) -> None:
        if self._f is not None:
            self._w.writerow((ev.t_us / 1e6, ev.severity.name, ev.kind, ev.text))


def read_truth(path: str | Path) -> dict[str, list]:
    """Read a truth CSV back into columns (floats where numeric; for tools and tests)."""
    with open(path, newline="") as f:
        r = csv.reader(f)
        header = next(r)
        cols: dict[str, list] = {h: [] for h in header}
        for row in r:
            for h, x in zip(header, row):
                if h == "mode":
                    cols[h].append(x)
                else:
                    cols[h].append(float(x))
    return cols
