"""Ground-truth flight log: one CSV row per sample of sim time.

Columns (NED/FRD, SI units; see `COLUMNS`): sim time [s], mode, armed, landed state,
position, velocity, quaternion (FRD->NED, w first), Euler angles, body rates, geodetic
position, per motor i = 1..4 the commanded thrust, the actual thrust and lambda_i, the
motor estimator's lam_hat_i, its sigma and the degraded flag (`VehicleView.diagnosis`,
issue 14), and
``touchdown_speed``: the worst vertical speed at ground contact as the model saw it
since the vehicle was last in the air (`VehicleView.touchdown_speed`; 0 in flight). The
velocity columns cannot give it: the contact clamps the velocity within one physics
step, between two rows. Then the true wind at the vehicle, ``wind_n, wind_e, wind_d``
[m/s] NED (`VehicleView.wind_ned`; 0 in still air).
Floats are written in their shortest form that reads back to the same double (orjson's
number formatting: exact, and a tenth of the cost of ``%.15g``), non-finite ones as
``nan``/``inf``; integers as integers. Two runs with the same trajectory write
byte-identical files.
Also an ``events.csv`` beside it: one row per vehicle event (the STATUSTEXT stream).
"""
from __future__ import annotations

import csv
import io
from pathlib import Path

import orjson

from sitl.api import VehicleView
from sitl.telemetry.logfile import BUFFER_BYTES, LogFile, LogSet

COLUMNS = (
    "t_s", "mode", "armed", "landed_state",
    "n", "e", "d", "vn", "ve", "vd",
    "qw", "qx", "qy", "qz", "roll", "pitch", "yaw", "p", "q", "r",
    "lat", "lon", "alt", "on_ground",
    "f_cmd1", "f_cmd2", "f_cmd3", "f_cmd4",
    "f_act1", "f_act2", "f_act3", "f_act4",
    "lam1", "lam2", "lam3", "lam4",
    # issue 14: the motor estimator next to the true lambda (NaN while FD_EST_EN is 0)
    "lam_hat1", "lam_hat2", "lam_hat3", "lam_hat4", "lam_sd1", "lam_sd2", "lam_sd3", "lam_sd4",
    "degraded1", "degraded2", "degraded3", "degraded4", "diag_held",
    "touchdown_speed",
    "wind_n", "wind_e", "wind_d",    # issue 13: the true wind at the vehicle [m/s] NED
)
# A row is written in three parts: t_s and mode; the 3 ints armed, landed_state, then the
# 19 state floats, lat, lon, alt, on_ground and the 8 thrusts (every row); then lambda, the
# estimator's 8 floats and 5 flags, touchdown_speed and the wind, formatted again only when
# they changed (most rows repeat them). `format_row` is the whole row in one call.
_NO_DIAG = (float("nan"),) * 8 + (0, 0, 0, 0, 1)
_INF = float("inf")
UNITS = {
    "t_s": "s", "n": "m", "e": "m", "d": "m", "vn": "m/s", "ve": "m/s", "vd": "m/s",
    "roll": "rad", "pitch": "rad", "yaw": "rad", "p": "rad/s", "q": "rad/s", "r": "rad/s",
    "lat": "deg", "lon": "deg", "alt": "m AMSL",
    **{f"f_cmd{i}": "N" for i in range(1, 5)}, **{f"f_act{i}": "N" for i in range(1, 5)},
    "touchdown_speed": "m/s", "wind_n": "m/s", "wind_e": "m/s", "wind_d": "m/s",
}


def _item(x):
    """orjson's fallback for a type it does not know (a numpy scalar): its Python value."""
    return x.item()


def fields(values: tuple) -> bytes:
    """``values`` (ints and floats; a bool must be given as an int) as CSV fields, without
    the newline: the shortest text that reads back to each value; ``nan``/``inf`` where
    JSON has no number (orjson writes null: that rare row takes the slow path)."""
    text = orjson.dumps(values, default=_item)
    if b"null" in text:
        return ",".join(_field(x) for x in values).encode()
    return text[1:-1]


def _field(x) -> str:
    x = x.item() if hasattr(x, "item") else x
    if not isinstance(x, float):
        return str(int(x))
    return repr(x) if x != x or x in (_INF, -_INF) else orjson.dumps(x).decode()


def format_row(values: tuple) -> bytes:
    """One CSV line of the truth log for ``values`` in `COLUMNS` order (mode a str)."""
    return b"%s,%s,%s\n" % (fields(values[:1]), values[1].encode(), fields(values[2:]))


class TruthCsv(LogFile):
    """Writes ``vehicle.state`` (a `sitl.api.VehicleState`) and the mode on each
    `sample()`; ``vehicle`` is read through `sitl.api.VehicleView` only."""

    def __init__(self, path: str | Path, vehicle: VehicleView, logs: LogSet | None = None):
        super().__init__(path, "truth CSV", binary=True, logs=logs)
        self.vehicle = vehicle
        self.put((",".join(COLUMNS) + "\n").encode())
        self.rows = 0
        self._slow: tuple | None = None    # the last row's slow columns, and their text
        self._slow_text = b""
        self._modes: dict = {}             # Mode -> b",NAME,"

    def sample(self) -> None:
        if self._fd is None:
            return
        v = self.vehicle
        s = v.state
        slow = s.lam + _diag(v.diagnosis) + (v.touchdown_speed,) + v.wind_ned
        if slow != self._slow:
            self._slow, self._slow_text = slow, b",%s\n" % fields(slow)
        mode = v.mode
        m = self._modes.get(mode)
        if m is None:
            m = self._modes[mode] = b",%s," % mode.name.encode()
        row = (fields((s.t_us / 1e6,)) + m
               + fields((int(v.armed), int(v.landed_state)) + s.pos_ned + s.v_ned
                        + s.q_frd_ned + s.euler + s.omega_frd
                        + (s.lat_deg, s.lon_deg, s.alt_amsl, int(s.on_ground))
                        + s.f_cmd + s.f_actual)
               + self._slow_text)
        self._buf.append(row)          # `LogFile.put` inlined (the hot path)
        self._n += len(row)
        if self._n >= BUFFER_BYTES:
            self.flush()
        self.rows += 1


def _diag(d) -> tuple:
    """lam_hat1..4, lam_sd1..4, degraded1..4 (0/1), diag_held (0/1) of a MotorDiagnosis."""
    if d is None:
        return _NO_DIAG
    g = d.degraded
    return d.lam_hat + d.sigma + (int(g[0]), int(g[1]), int(g[2]), int(g[3]), int(d.held))


class EventCsv(LogFile):
    """One row per `sitl.api.Event`: t_s, severity, kind, text. Written through: a crash or
    failsafe event is in the file as soon as it happened."""

    def __init__(self, path: str | Path, logs: LogSet | None = None):
        super().__init__(path, "events CSV", binary=False, logs=logs, write_through=True)
        self._row = io.StringIO()
        self._w = csv.writer(self._row)
        self._put(("t_s", "severity", "kind", "text"))

    def _put(self, row) -> None:
        self._row.seek(0)
        self._row.truncate()
        self._w.writerow(row)
        self.put(self._row.getvalue())

    def __call__(self, ev) -> None:
        if self._fd is not None:
            self._put((ev.t_us / 1e6, ev.severity.name, ev.kind, ev.text))


def read_truth(path: str | Path) -> dict[str, list]:
    """Read a truth CSV back into columns (floats where numeric; for tools and tests). A
    last row without its newline (a run killed while writing it) is not read."""
    with open(path, newline="") as f:
        text = f.read()
    if not text.endswith("\n"):
        text = text[:text.rfind("\n") + 1]
    r = csv.reader(io.StringIO(text))
    header = next(r)
    cols: dict[str, list] = {h: [] for h in header}
    for row in r:
        for h, x in zip(header, row):
            if h == "mode":
                cols[h].append(x)
            else:
                cols[h].append(float(x))
    return cols
