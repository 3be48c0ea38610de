"""The parameter table: the union of every area's declarations.

Each area owns one module with a ``PARAMS`` list of `sitl.params.Param`. A name may be
declared only once across all areas (checked at import).
"""
from __future__ import annotations

from sitl.params import Param
from sitl.paramdefs import (app, clock, commander, control, diagnosis, estimator, failsafe,
                            geo, logs, mavlink, model, payload, sensors, web, wind)

AREAS = {
    "model": model.PARAMS,
    "control": control.PARAMS,
    "diagnosis": diagnosis.PARAMS,
    "commander": commander.PARAMS,
    "failsafe": failsafe.PARAMS,
    "mavlink": mavlink.PARAMS,
    "sensors": sensors.PARAMS,
    "app": app.PARAMS,
    "payload": payload.PARAMS,     # issue 11: camera and gimbal
    "logs": logs.PARAMS,   # issue 12: ULog (SDLOG_*)
    "web": web.PARAMS,
    "wind": wind.PARAMS,
    "estimator": estimator.PARAMS,
    "geo": geo.PARAMS,
    "clock": clock.PARAMS,   # issue 17: SIM_SPEED
}

ALL: tuple[Param, ...] = tuple(p for ps in AREAS.values() for p in ps)

_seen: dict[str, str] = {}
for _area, _ps in AREAS.items():
    for _p in _ps:
        if _p.key in _seen:
            raise RuntimeError(f"parameter {_p.key} declared twice ({_seen[_p.key]}, {_area})")
        _seen[_p.key] = _area

BY_KEY: dict[str, Param] = {p.key: p for p in ALL}
MAVLINK: tuple[Param, ...] = tuple(sorted((p for p in ALL if p.section is None), key=lambda p: p.name))
SECTIONS: tuple[str, ...] = tuple(dict.fromkeys(p.section for p in ALL if p.section is not None))
