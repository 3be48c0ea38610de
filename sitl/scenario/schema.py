"""Scenario files: load and validate, before any emulator starts.

A scenario is a YAML mapping::

    name: square-mission            # default: the file's stem
    description: "..."
    config: ../default.yaml         # optional base vehicle config (relative to this file)
    vehicle: {params: {...}, ...}   # vehicle config overrides (validated like a config file)
    timeout: 120                    # [s sim] hard limit of the whole run
    telemetry_hz: 10                # [Hz] rate asked for the state messages on the API link
    max_speed: 5                    # optional: run at most 5x real time (timing-tight steps)
    timeline: [STEP, ...]           # executed in order
    schedule: [STEP, ...]           # fired concurrently when their `at`/`on` trigger comes
    expect: {NAME: LIMIT, ...}

A STEP has at most one action key and optional timing keys: ``at`` [s sim from the scenario
start, i.e. once the client is connected],
``after`` [s sim after the previous step], ``on`` (an event, waited for first), ``timeout``
[s sim] and ``label`` (a name expectations can refer to). Errors are `ScenarioError`,
one line naming the file, the key path and the reason.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sitl.api import Mode
from sitl.config import DEFAULT_CONFIG, ConfigError, load_config, read_yaml, validate
from sitl.scenario.expect import parse_expect
from sitl.scenario import world_actions
from sitl.scenario.plan import plan_action
from sitl.scenario.validate import ScenarioError, Validator



MODES = tuple(m.name for m in Mode)     # sitl.api.Mode: the one PX4 mode table
# event name -> kind of its value (None: takes no value)
EVENTS: dict[str, str | None] = {
    "armed": None, "disarmed": None, "in_air": None, "landed": None,
    "takeoff_complete": None, "mission_complete": None, "crash": None,
    "mission_item_reached": "int", "mode": "mode",
    "altitude_above": "float", "altitude_below": "float",
    "arrived": "float", "time": "float",
}
ACTIONS = ("arm", "disarm", "takeoff", "land", "rtl", "hold", "mode", "mission",
           "start_mission", "goto", "yaw", "speed", "param", "lambda", "fail_motor",
           "clear_motor", "wait", *world_actions.ACTIONS)
TIMING = ("at", "after", "on", "timeout", "label")
DEFAULT_WAIT_TIMEOUT = 60.0  # [s sim]


@dataclass(frozen=True)
class EventSpec:
    """Any of ``names`` (with its value, e.g. seq or altitude) ends the wait."""

    names: tuple[tuple[str, Any], ...]

    def __str__(self) -> str:
        return " or ".join(n if v is None else f"{n}={v}" for n, v in self.names)


@dataclass(frozen=True)
class Waypoint:
    """Local (n, e [m] from home) or global (lat, lon [deg]); alt [m] above home."""

    alt: float
    n: float | None = None
    e: float | None = None
    lat: float | None = None
    lon: float | None = None


@dataclass
class Step:
    index: int
    key: str                     # "timeline[3]" for messages
    action: str | None           # None: a pure delay / wait for `on`
    args: dict = field(default_factory=dict)
    at: float | None = None      # [s sim from the scenario start]
    after: float | None = None   # [s sim after the previous step]
    on: EventSpec | None = None
    timeout: float = DEFAULT_WAIT_TIMEOUT
    label: str | None = None

    def describe(self) -> str:
        a = self.action or "delay"
        return f"{self.key} {a}" + (f" ({self.label})" if self.label else "")


@dataclass
class Scenario:
    name: str
    path: str
    description: str
    config_path: str | None
    overrides: dict
    timeout: float
    telemetry_hz: float
    timeline: list[Step]
    schedule: list[Step]
    expect: dict[str, dict]
    max_speed: float | None
    raw: dict                    # the validated source mapping (campaigns derive from it)


class _V(Validator):
    """The scenario checks: events and positions (the generic ones are `Validator`'s)."""

    # ---- events -------------------------------------------------------------------
    def event(self, key: str, v: Any) -> EventSpec:
        items = v if isinstance(v, list) else [v]
        if not items:
            raise self.err(key, "empty event list")
        out = []
        for i, it in enumerate(items):
            k = f"{key}[{i}]" if isinstance(v, list) else key
            if isinstance(it, str):
                name, val = it, None
            elif isinstance(it, dict) and len(it) == 1:
                (name, val), = it.items()
            else:
                raise self.err(k, f"expected an event name or {{name: value}}, got {it!r}")
            if name not in EVENTS:
                raise self.err(k, f"unknown event {name!r} (known: {', '.join(EVENTS)})")
            kind = EVENTS[name]
            if kind is None and val is not None:
                raise self.err(k, f"event {name!r} takes no value")
            if kind == "int":
                val = self.int_(f"{k}.{name}", val, 0, 10000)
            elif kind == "float":
                if val is None and name == "arrived":
                    val = 1.0
                val = self.num(f"{k}.{name}", val, 0.0)
            elif kind == "mode":
                if val not in MODES:
                    raise self.err(f"{k}.{name}", f"unknown mode {val!r} (known: {', '.join(MODES)})")
            out.append((name, val))
        return EventSpec(tuple(out))

    # ---- positions ------------------------------------------------------------------
    def waypoint(self, key: str, v: Any, frame: str) -> Waypoint:
        if isinstance(v, list):
            if len(v) != 3:
                raise self.err(key, f"expected [{'n, e' if frame == 'local' else 'lat, lon'}, alt], got {v!r}")
            a, b, alt = (self.num(f"{key}[{i}]", x) for i, x in enumerate(v))
            v = {"n": a, "e": b, "alt": alt} if frame == "local" else {"lat": a, "lon": b, "alt": alt}
        self.mapping(key, v, ("n", "e", "lat", "lon", "alt"), ("alt",))
        alt = self.num(f"{key}.alt", v["alt"], 0.0, 10000.0)
        if "n" in v or "e" in v:
            if "lat" in v or "lon" in v:
                raise self.err(key, "give either n/e or lat/lon, not both")
            return Waypoint(alt, n=self.num(f"{key}.n", v.get("n", 0.0), -1e5, 1e5),
                            e=self.num(f"{key}.e", v.get("e", 0.0), -1e5, 1e5))
        if "lat" in v and "lon" in v:
            return Waypoint(alt, lat=self.num(f"{key}.lat", v["lat"], -90, 90),
                            lon=self.num(f"{key}.lon", v["lon"], -180, 180))
        raise self.err(key, "needs n and e (local, metres from home) or lat and lon")


def _action_args(v: _V, key: str, action: str, val: Any) -> dict:
    """Validate one action's value; return normalised arguments."""
    k = f"{key}.{action}"
    if action in ("land", "rtl", "hold", "start_mission"):
        if val not in (True, None, {}):
            raise v.err(k, "takes no arguments (write `true`)")
        return {}
    if action in ("arm", "disarm"):
        if val in (True, None):
            return {"force": False}
        v.mapping(k, val, ("force",))
        force = val.get("force", False)
        if not isinstance(force, bool):
            raise v.err(f"{k}.force", f"expected true or false, got {force!r}")
        return {"force": force}
    if action == "takeoff":
        if not isinstance(val, dict):
            val = {"alt": val}
        v.mapping(k, val, ("alt",), ("alt",))
        return {"alt": v.num(f"{k}.alt", val["alt"], 0.0, 1000.0, open_lo=True)}
    if action == "mode":
        if val not in MODES:
            raise v.err(k, f"unknown mode {val!r} (known: {', '.join(MODES)})")
        return {"mode": val}
    if action == "mission" and isinstance(val, dict) and "plan" in val:
        return plan_action(v, k, val, getattr(v, "base_dir", Path(".")))  # a QGC .plan
    if action == "mission":
        v.mapping(k, val, ("frame", "waypoints", "speed", "acceptance_radius", "hold", "start"),
                  ("waypoints",))
        frame = val.get("frame", "local")
        if frame not in ("local", "global"):
            raise v.err(f"{k}.frame", f"expected local or global, got {frame!r}")
        wps = val["waypoints"]
        if not isinstance(wps, list) or not wps:
            raise v.err(f"{k}.waypoints", "expected a non-empty list of waypoints")
        out = {"waypoints": [v.waypoint(f"{k}.waypoints[{i}]", w, frame) for i, w in enumerate(wps)],
               "acceptance_radius": v.num(f"{k}.acceptance_radius",
                                          val.get("acceptance_radius", 1.0), 0.0, 1000.0, True),
               "hold": v.num(f"{k}.hold", val.get("hold", 0.0), 0.0, 3600.0),
               "speed": None, "start": False}
        if "speed" in val:
            out["speed"] = v.num(f"{k}.speed", val["speed"], 0.0, 100.0, True)
        start = val.get("start", False)
        if not isinstance(start, bool):
            raise v.err(f"{k}.start", f"expected true or false, got {start!r}")
        out["start"] = start
        return out
    if action == "goto":
        if not isinstance(val, (dict, list)):
            raise v.err(k, f"expected {{n, e, alt}} or {{lat, lon, alt}}, got {val!r}")
        yaw = None
        if isinstance(val, dict) and "yaw" in val:
            val = dict(val)
            yaw = v.num(f"{k}.yaw", val.pop("yaw"), -360.0, 360.0)
        return {"target": v.waypoint(k, val, "local"), "yaw": yaw}
    if action == "yaw":
        return {"yaw": v.num(k, val, -360.0, 360.0)}
    if action == "speed":
        return {"speed": v.num(k, val, 0.0, 100.0, True)}
    if action == "param":
        if not isinstance(val, dict) or not val:
            raise v.err(k, "expected a mapping {PARAM_NAME: value}")
        from sitl import paramdefs
        known = {p.name: p for p in paramdefs.MAVLINK}
        out = {}
        for name, x in val.items():
            p = known.get(name)
            if p is None:
                raise v.err(f"{k}.{name}", "unknown MAVLink parameter")
            try:
                out[name] = p.coerce(x)
            except ValueError as e:
                raise v.err(f"{k}.{name}", str(e)) from None
        return {"values": out}
    if action == "lambda":
        if not isinstance(val, dict) or not val:
            raise v.err(k, "expected a mapping {motor: lambda}, e.g. {1: 0.7}")
        out = {}
        duration = 0.0
        for m, lam in val.items():
            if m == "duration":   # [s sim] the vehicle restores the motors after this
                duration = v.num(f"{k}.duration", lam, 0.0, 3600.0)
                continue
            mi = v.int_(f"{k}.{m}", int(m) if isinstance(m, str) and m.isdigit() else m, 1, 4)
            out[mi] = v.num(f"{k}.{m}", lam, 0.0, 1.0)
        if not out:
            raise v.err(k, "expected at least one {motor: lambda}, e.g. {1: 0.7}")
        return {"values": out, "duration": duration}
    if action == "fail_motor" and isinstance(val, dict):
        v.mapping(k, val, ("motors", "duration"), ("motors",))
        return {"motors": v.motors(f"{k}.motors", val["motors"]),
                "duration": v.num(f"{k}.duration", val.get("duration", 0.0), 0.0, 3600.0)}
    if action in ("fail_motor", "clear_motor"):
        return {"motors": v.motors(k, val), "duration": 0.0}
    if action in world_actions.ACTIONS:
        return world_actions.args(v, k, action, val)
    if action == "wait":
        return {"event": v.event(k, val if not isinstance(val, dict) or "event" not in val
                                 else val["event"])}
    raise v.err(k, "unknown action")  # unreachable: keys are checked first


def _step(v: _V, key: str, index: int, raw: Any, labels: set[str]) -> Step:
    if not isinstance(raw, dict):
        raise v.err(key, f"expected a mapping (one action and timing keys), got {raw!r}")
    if True in raw and "on" not in raw:  # YAML 1.1 reads a bare `on:` key as true
        raw = {("on" if k is True else k): x for k, x in raw.items()}
    acts = [a for a in raw if a in ACTIONS]
    for a in raw:
        if a not in ACTIONS and a not in TIMING:
            raise v.err(f"{key}.{a}", f"unknown key (actions: {', '.join(ACTIONS)}; "
                                      f"timing: {', '.join(TIMING)})")
    if len(acts) > 1:
        raise v.err(key, f"one action per step, got {', '.join(acts)}")
    action = acts[0] if acts else None
    st = Step(index, key, action)
    if action:
        st.args = _action_args(v, key, action, raw[action])
    if "at" in raw:
        st.at = v.num(f"{key}.at", raw["at"], 0.0)
    if "after" in raw:
        st.after = v.num(f"{key}.after", raw["after"], 0.0)
    if "on" in raw:
        st.on = v.event(f"{key}.on", raw["on"])
    if action == "wait":
        wv = raw["wait"]
        if isinstance(wv, dict) and "timeout" in wv:
            v.mapping(f"{key}.wait", wv, ("event", "timeout"), ("event",))
            st.timeout = v.num(f"{key}.wait.timeout", wv["timeout"], 0.0, open_lo=True)
    if "timeout" in raw:
        st.timeout = v.num(f"{key}.timeout", raw["timeout"], 0.0, open_lo=True)
    if sum(x is not None for x in (st.at, st.after)) > 1:
        raise v.err(key, "give `at` or `after`, not both")
    if action is None and st.at is None and st.after is None and st.on is None:
        raise v.err(key, "a step needs an action or a timing key")
    if "label" in raw:
        lab = raw["label"]
        if not isinstance(lab, str) or not lab or lab in labels or lab in ("end", "fault"):
            raise v.err(f"{key}.label", f"expected a new non-empty name, got {lab!r}")
        labels.add(lab)
        st.label = lab
    return st


TOP = ("name", "description", "config", "vehicle", "timeout", "telemetry_hz", "max_speed",
       "timeline", "schedule", "expect")


def validate_scenario(data: Any, path: str | Path, base_dir: Path | None = None) -> Scenario:
    """Validate a scenario mapping (already parsed) that came from ``path``."""
    path = str(path)
    v = _V(path)
    if not isinstance(data, dict):
        raise v.err("(top level)", "expected a mapping")
    v.mapping("(top level)", data, TOP, ("timeline",))
    base_dir = base_dir if base_dir is not None else Path(path).parent
    v.base_dir = base_dir           # mission plans are relative to the scenario file
    name = data.get("name", Path(path).stem)
    if not isinstance(name, str) or not name.strip():
        raise v.err("name", f"expected a non-empty string, got {name!r}")
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise v.err("description", "expected a string")
    cfg_path = data.get("config")
    if cfg_path is not None:
        if not isinstance(cfg_path, str):
            raise v.err("config", "expected a path")
        cfg_path = str((base_dir / cfg_path).resolve())
        if not Path(cfg_path).is_file():
            raise v.err("config", f"file not found: {cfg_path}")
    overrides = data.get("vehicle") or {}
    if not isinstance(overrides, dict):
        raise v.err("vehicle", "expected a mapping of config sections")
    try:  # the same validation the emulator applies, so bad overrides fail here first
        if cfg_path is None and not DEFAULT_CONFIG.is_file():
            validate(overrides, path)
        else:
            load_config(cfg_path, overrides)
    except ConfigError as e:
        where = "" if e.file == path else f" (merged onto {e.file})"
        key = "vehicle" if e.key.startswith("(") else f"vehicle.{e.key}"
        raise v.err(key, e.reason + where) from None
    timeout = v.num("timeout", data.get("timeout", 300.0), 0.0, 86400.0, open_lo=True)
    hz = v.num("telemetry_hz", data.get("telemetry_hz", 20.0), 1.0, 1000.0)
    max_speed = None
    if "max_speed" in data:
        max_speed = v.num("max_speed", data["max_speed"], 0.0, 1e6, open_lo=True)
    labels: set[str] = set()
    tl = data["timeline"]
    if not isinstance(tl, list) or not tl:
        raise v.err("timeline", "expected a non-empty list of steps")
    timeline = [_step(v, f"timeline[{i}]", i, s, labels) for i, s in enumerate(tl)]
    sch = data.get("schedule") or []
    if not isinstance(sch, list):
        raise v.err("schedule", "expected a list of steps")
    schedule = [_step(v, f"schedule[{i}]", i, s, labels) for i, s in enumerate(sch)]
    for st in schedule:
        if st.at is None and st.on is None:
            raise v.err(st.key, "a scheduled step needs `at` or `on`")
        if st.action in (None, "wait"):
            raise v.err(st.key, "a scheduled step needs an action other than wait")
    expect = parse_expect(v, data.get("expect"), labels)
    return Scenario(name=name.strip(), path=path, description=desc, config_path=cfg_path,
                    overrides=copy.deepcopy(overrides), timeout=timeout, telemetry_hz=hz,
                    timeline=timeline, schedule=schedule, expect=expect,
                    max_speed=max_speed, raw=copy.deepcopy(data))


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file; raises ScenarioError naming file, key, reason."""
    try:
        data = read_yaml(path)
    except ConfigError as e:
        raise ScenarioError(e.file, e.key, e.reason) from None
    return validate_scenario(data, path)
