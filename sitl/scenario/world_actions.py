"""The scenario actions of issue 13, checked here (one line in `schema._action_args`):

    - wind: {speed: 8, direction: 270, elevation: 0, turbulence: 7.7}
      the SIM_WIND_* parameters (any subset; m/s, deg from, deg, W20 m/s), set in flight
      like a `param` action
    - gust: {speed: 6, direction: 90, rise: 1.5, hold: 2}
      a discrete 1-cos gust starting now: speed [m/s] peak, from direction [deg], rise
      [s] (and fall), hold [s] at the peak (SIM_WIND_G_*, the speed set last)
    - failure: {unit: gps, type: off, instance: 0, duration: 10, value: 20}
      MAV_CMD_INJECT_FAILURE as PX4 takes it (unit and type by name: `sitl.failures`),
      duration [s sim] (0: until a `type: ok`), value: GPS WRONG offset [m]
"""
from __future__ import annotations

from typing import Any

from sitl import failures, paramdefs

ACTIONS = ("wind", "gust", "failure")
_WIND = {"speed": "SIM_WIND_SPD", "direction": "SIM_WIND_DIR", "elevation": "SIM_WIND_DIR_Z",
         "turbulence": "SIM_WIND_TURB"}
_GUST = {"direction": "SIM_WIND_G_DIR", "rise": "SIM_WIND_G_RISE",
         "hold": "SIM_WIND_G_HOLD", "speed": "SIM_WIND_G_SPD"}   # speed last: starts it
UNITS = {name: u for u, name in failures.UNIT_NAMES.items()}
TYPES = {name: t for t, name in failures.TYPE_NAMES.items()}


def args(v, k: str, action: str, val: Any) -> dict:
    """Normalised arguments: wind, gust -> {"values": {PARAM: value}} (a `param` action);
    failure -> {"unit", "type", "instance", "duration", "value"} (numbers)."""
    if action == "wind":
        v.mapping(k, val, tuple(_WIND))
        if not val:
            raise v.err(k, f"expected some of {', '.join(_WIND)}")
        out = {}
        for key, x in val.items():
            p = paramdefs.BY_KEY[f"params.{_WIND[key]}"]
            out[p.name] = v.num(f"{k}.{key}", x, p.lo, p.hi)
        return {"values": out}
    if action == "gust":
        v.mapping(k, val, tuple(_GUST), ("speed",))
        out = {}
        for key in _GUST:           # the shape first, the speed (the trigger) last
            if key in val:
                p = paramdefs.BY_KEY[f"params.{_GUST[key]}"]
                out[p.name] = v.num(f"{k}.{key}", val[key], p.lo, p.hi)
        return {"values": out}
    v.mapping(k, val, ("unit", "type", "instance", "duration", "value"), ("unit", "type"))
    if val["type"] is False:    # YAML 1.1 reads a bare `off` as false
        val = {**val, "type": "off"}
    unit, ftype = UNITS.get(val["unit"]), TYPES.get(val["type"])
    if unit is None:
        raise v.err(f"{k}.unit", f"unknown unit {val['unit']!r} (known: {', '.join(UNITS)})")
    if ftype is None or not failures.supported(unit, ftype):
        ok = ", ".join(failures.TYPE_NAMES[t] for t in (0,) + failures.TYPES[unit])
        raise v.err(f"{k}.type", f"{val['type']!r} is not a failure of {val['unit']} ({ok})")
    return {"unit": unit, "type": ftype,
            "instance": v.int_(f"{k}.instance", val.get("instance", 0), 0,
                               failures.INSTANCES[unit]),
            "duration": v.num(f"{k}.duration", val.get("duration", 0.0), 0.0, 3600.0),
            "value": v.num(f"{k}.value", val.get("value", 0.0), -1000.0, 1000.0)}
