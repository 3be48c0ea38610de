"""Vehicle telemetry on Zenoh: JSON payloads under ``sitl/<sysid>/``.

| key                 | when                          | payload (JSON object)                       |
|---------------------|-------------------------------|---------------------------------------------|
| sitl/<sysid>/pose   | 50 Hz sim time                | t, pos_ned, v_ned, lat, lon, alt, q, euler, omega_frd |
| sitl/<sysid>/motors | 50 Hz sim time                | t, f_cmd, f_actual, lam (index k = motor k+1) |
| sitl/<sysid>/status | 1 Hz sim time and on change   | t, armed, mode, landed_state, battery, crashed, crash_reason |
| sitl/<sysid>/faults | at start and on every change  | t, lam, failed_motors, active               |
| sitl/<sysid>/events | each event (= each STATUSTEXT) | t, severity, kind, text, data              |
| sitl/<sysid>/camera | each photo                    | t, index, lat, lon, alt, alt_rel, pos_ned, q, trigger |
| sitl/<sysid>/diagnosis | 10 Hz sim time (issue 14)  | t, lam_hat, sigma, degraded, held (motor estimator; absent while FD_EST_EN 0) |
| sitl/<sysid>/wind   | 10 Hz sim time                | t, wind_ned (true wind at the vehicle [m/s]) |

``t`` is sim time [s]. Frames NED/FRD, SI units, angles in rad, lat/lon in deg, alt AMSL [m].
The session is a Zenoh peer listening on tcp/127.0.0.1:(7447 + instance) with multicast
scouting off: nothing leaves loopback unless a --zenoh-config file says otherwise.
zenoh is imported here only, and this module only when the bridge is enabled.
"""
from __future__ import annotations

import json

import orjson
import zenoh

from sitl.api import VehicleView

ZENOH_PORT_BASE = 7447
DIAG_PERIOD_US = 100_000    # [us] sitl/<sysid>/diagnosis at 10 Hz sim time
WIND_PERIOD_US = 100_000    # [us] sim time between wind samples (issue 13)


def zenoh_port(instance: int) -> int:
    return ZENOH_PORT_BASE + instance


def default_config(instance: int) -> "zenoh.Config":
    """Peer on loopback only: listen on tcp/127.0.0.1:7447+instance, no multicast scouting."""
    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("listen/endpoints", json.dumps([f"tcp/127.0.0.1:{zenoh_port(instance)}"]))
    c.insert_json5("scouting/multicast/enabled", "false")
    return c


def load_config(path: str) -> "zenoh.Config":
    """A user's Zenoh config file (JSON5), used as is. Raises ValueError with a reason."""
    try:
        return zenoh.Config.from_file(str(path))
    except Exception as e:  # zenoh raises its own ZError with a readable message
        raise ValueError(f"{path}: {e}") from None


def dumps(obj) -> str:
    """Compact JSON of ``obj`` (orjson: a twentieth of json.dumps' cost, the same
    numbers); NaN and inf, which JSON has no number for, become null; tuples arrays."""
    try:
        return orjson.dumps(obj, default=_item).decode()
    except TypeError:   # an integer beyond 64 bits or a key not a str: the slow way
        return json.dumps(obj, default=str, separators=(",", ":"))


def _item(x):
    """A value orjson does not know: a numpy scalar as its Python value, else its text."""
    return x.item() if hasattr(x, "item") else str(x)


def battery_of(vehicle: VehicleView) -> dict:
    """The status payload's battery object: remaining [1], voltage [V], current [A]."""
    b = vehicle.battery_reading()
    return {"remaining": b.remaining, "voltage": b.voltage, "current": b.current}


class ZenohBridge:
    """One Zenoh session for all vehicles of the process."""

    def __init__(self, instance: int, config_file: str | None = None):
        cfg = load_config(config_file) if config_file else default_config(instance)
        self.endpoint = None if config_file else f"tcp/127.0.0.1:{zenoh_port(instance)}"
        self.session = zenoh.open(cfg)
        self.publishers: list[VehiclePublisher] = []

    def add_vehicle(self, vehicle: VehicleView, status_period_us: int = 1_000_000) -> "VehiclePublisher":
        p = VehiclePublisher(self.session, vehicle, status_period_us)
        self.publishers.append(p)
        return p

    def close(self) -> None:
        for p in self.publishers:
            p.close()
        self.publishers.clear()
        if self.session is not None:
            self.session.close()
            self.session = None


def _plain(v):
    """An event's data value as JSON: numbers, strings, lists of numbers; else its str."""
    if isinstance(v, (int, float, str, bool)) or v is None:
        return v
    if isinstance(v, (tuple, list)) and all(isinstance(x, (int, float)) for x in v):
        return list(v)
    return str(v)


class VehiclePublisher:
    """Publishes one vehicle. `pose` and `motors` are called by the app at their sim-time
    rates (exact sample instants); `poll` after every chunk (status, faults); events as
    they are emitted."""

    def __init__(self, session, vehicle: VehicleView, status_period_us: int):
        self.v = vehicle
        base = f"sitl/{vehicle.sysid}/"
        enc = zenoh.Encoding.APPLICATION_JSON
        self._pub = {k: session.declare_publisher(base + k, encoding=enc)
                     for k in ("pose", "motors", "status", "faults", "events", "camera",
                               "diagnosis", "wind")}
        self.status_period_us = status_period_us
        self._next_status = 0
        self._last_status_key = None
        self._last_faults = None
        self._next_diag = 0        # [us] issue 14: next diagnosis sample
        self._next_wind = 0     # [us] sim time of the next wind sample
        vehicle.subscribe(self.event)

    def pose_payload(self) -> str:
        s = self.v.state
        return dumps({"t": s.t_us / 1e6, "pos_ned": s.pos_ned, "v_ned": s.v_ned,
                      "lat": s.lat_deg, "lon": s.lon_deg, "alt": s.alt_amsl,
                      "q": s.q_frd_ned, "euler": s.euler, "omega_frd": s.omega_frd})

    def motors_payload(self) -> str:
        s = self.v.state
        return dumps({"t": s.t_us / 1e6, "f_cmd": s.f_cmd, "f_actual": s.f_actual,
                      "lam": s.lam})

    def pose(self) -> None:
        self._pub["pose"].put(self.pose_payload())

    def motors(self) -> None:
        self._pub["motors"].put(self.motors_payload())

    def poll(self) -> None:
        v = self.v
        t = v.t_us
        crashed = bool(v.crashed)
        key = (v.armed, v.mode, v.landed_state, crashed)
        if key != self._last_status_key or t >= self._next_status:
            self._last_status_key = key
            self._next_status = t - t % self.status_period_us + self.status_period_us
            self._pub["status"].put(dumps({
                "t": t / 1e6, "armed": bool(v.armed), "mode": v.mode.name,
                "landed_state": v.landed_state.name, "battery": battery_of(v),
                "crashed": crashed, "crash_reason": v.crash_reason if crashed else ""}))
        faults = self._faults()
        if faults != self._last_faults:
            self._last_faults = faults
            lam, active = faults
            self._pub["faults"].put(dumps({
                "t": t / 1e6, "lam": lam,
                "failed_motors": [i + 1 for i, x in enumerate(lam) if x < 1.0],
                "active": active}))

        if t >= self._next_wind:
            self._next_wind = t - t % WIND_PERIOD_US + WIND_PERIOD_US
            self._pub["wind"].put(dumps({"t": t / 1e6, "wind_ned": list(v.wind_ned)}))
        if t >= self._next_diag:
            self._next_diag = t - t % DIAG_PERIOD_US + DIAG_PERIOD_US
            payload = self.diagnosis_payload()
            if payload is not None:
                self._pub["diagnosis"].put(payload)

    # --- issue 14: motor diagnosis ---
    def diagnosis_payload(self) -> str | None:
        """The motor estimator's belief (VehicleView.diagnosis), None while none runs."""
        d = self.v.diagnosis
        if d is None:
            return None
        return dumps({"t": self.v.t_us / 1e6, "lam_hat": list(d.lam_hat),
                      "sigma": list(d.sigma), "degraded": [bool(x) for x in d.degraded],
                      "held": bool(d.held)})

    def _faults(self) -> tuple:
        """(lam per motor, other active injected failures as sorted strings)."""
        return (list(self.v.state.lam), sorted(self.v.injected_failures()))

    def event(self, ev) -> None:
        if self._pub is None:
            return
        self._pub["events"].put(dumps({
            "t": ev.t_us / 1e6, "severity": ev.severity.name, "kind": ev.kind,
            "text": ev.text, "data": {k: _plain(v) for k, v in ev.data.items()}}))
        if ev.kind == "camera_image":    # a photo of the vehicle's camera (sitl/payload)
            d = ev.data
            self._pub["camera"].put(dumps({
                "t": d["t_us"] / 1e6, "index": d["index"], "lat": d["lat_deg"],
                "lon": d["lon_deg"], "alt": d["alt_amsl"], "alt_rel": d["alt_rel"],
                "pos_ned": list(d["pos_ned"]), "q": list(d["q_ned"]), "trigger": d["trigger"]}))

    def close(self) -> None:
        if self._pub is not None:
            for p in self._pub.values():
                p.undeclare()
            self._pub = None
