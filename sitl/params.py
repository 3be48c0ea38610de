"""One declaration per parameter, used by the MAVLink param protocol, the config loader and
the README generator alike.

A declaration (`Param`) is either
- a MAVLink parameter (``section is None``): served over the param protocol under ``name``
  (<= 16 chars, PX4 spelling where PX4 has one) and settable in a vehicle config under
  ``params: {NAME: value}``; or
- a config-only entry (``section`` set): read from ``section.name`` in the YAML file
  (e.g. ``vehicle.mass``) and not visible over MAVLink (physical constants of the airframe,
  link tables, noise settings ...).

The declarations themselves live in ``sitl/paramdefs/<area>.py`` (one list per area, so that
each subsystem owns its table); ``sitl.paramdefs.ALL`` is the union. This module holds the
mechanism only: the `Param` record, value checking, and the runtime `ParamStore`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable

# MAVLink MAV_PARAM_TYPE values we use.
MAV_PARAM_TYPE_INT32 = 6
MAV_PARAM_TYPE_REAL32 = 9

KINDS = ("float", "int", "bool", "str", "enum", "list")


@dataclass(frozen=True)
class Param:
    """A single parameter declaration.

    name     MAVLink id (<= 16 chars) or config key inside ``section``.
    default  default value (already of the right kind).
    unit     unit string ("m", "m/s", "rad", "N", "1", "s", "" for enums ...).
    lo, hi   inclusive numeric range (None = unbounded on that side).
    doc      one sentence, shown in the README table.
    kind     "float" | "int" | "bool" | "str" | "enum" | "list".
    section  None for MAVLink parameters, else the YAML section (``vehicle``, ``motor`` ...).
    choices  allowed values for kind "enum" (for an int param: documented value meanings).
    persist  False for parameters that must start at their default on every launch
             (e.g. the fault parameters SIM_MOTn_LAMBDA).
    """

    name: str
    default: Any
    unit: str
    lo: float | None
    hi: float | None
    doc: str
    kind: str = "float"
    section: str | None = None
    choices: tuple = ()
    persist: bool = True

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"{self.name}: unknown kind {self.kind!r}")
        if self.section is None:
            if len(self.name) > 16:
                raise ValueError(f"{self.name}: MAVLink param id longer than 16 chars")
            if self.kind not in ("float", "int"):
                raise ValueError(f"{self.name}: MAVLink params are float or int")
        err = self.check(self.default)
        if err:
            raise ValueError(f"{self.name}: default {self.default!r} invalid: {err}")

    @property
    def key(self) -> str:
        """Dotted config path: ``params.NAME`` or ``section.name``."""
        return f"params.{self.name}" if self.section is None else f"{self.section}.{self.name}"

    @property
    def mav_type(self) -> int:
        return MAV_PARAM_TYPE_INT32 if self.kind == "int" else MAV_PARAM_TYPE_REAL32

    def coerce(self, value: Any) -> Any:
        """Convert a YAML/MAVLink value to this param's kind, or raise ValueError with a reason."""
        k = self.kind
        if k == "float":
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"expected a number, got {type(value).__name__} {value!r}")
            value = float(value)
        elif k == "int":
            if isinstance(value, bool):
                raise ValueError(f"expected an integer, got {value!r}")
            if isinstance(value, float):
                if not math.isfinite(value) or value != int(value):
                    raise ValueError(f"expected an integer, got {value!r}")
                value = int(value)
            if not isinstance(value, int):
                raise ValueError(f"expected an integer, got {type(value).__name__} {value!r}")
        elif k == "bool":
            if not isinstance(value, bool):
                raise ValueError(f"expected true or false, got {value!r}")
        elif k in ("str", "enum"):
            if not isinstance(value, str):
                raise ValueError(f"expected a string, got {type(value).__name__} {value!r}")
        elif k == "list":
            if not isinstance(value, list):
                raise ValueError(f"expected a list, got {type(value).__name__} {value!r}")
        err = self.check(value)
        if err:
            raise ValueError(err)
        return value

    def check(self, value: Any) -> str | None:
        """Return None if ``value`` (already of the right kind) is acceptable, else a reason."""
        if self.kind in ("float", "int"):
            if isinstance(value, float) and not math.isfinite(value):
                return f"{value!r} is not finite"
            if self.lo is not None and value < self.lo:
                return f"{value!r} is below the minimum {self.lo:g}"
            if self.hi is not None and value > self.hi:
                return f"{value!r} is above the maximum {self.hi:g}"
            if self.kind == "int" and self.choices and value not in self.choices:
                return f"{value!r} is not one of {list(self.choices)}"
        if self.kind == "enum" and value not in self.choices:
            return f"{value!r} is not one of {list(self.choices)}"
        return None


Listener = Callable[[str, Any], None]


@dataclass
class ParamStore:
    """Runtime values of the MAVLink parameters of one vehicle.

    Index order is alphabetical by name (as PX4 serves them), hence stable across runs
    and releases that only add parameters at the end of the alphabet of an area.
    Consumers on hot paths cache values and register a listener, rather than looking
    names up every tick.
    """

    decls: tuple[Param, ...]
    values: dict[str, Any] = field(default_factory=dict)
    changed: set[str] = field(default_factory=set)  # names set away from their default
    _listeners: list[Listener] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.decls = tuple(sorted((p for p in self.decls if p.section is None),
                                  key=lambda p: p.name))
        self._by_name = {p.name: p for p in self.decls}
        self._index = {p.name: i for i, p in enumerate(self.decls)}
        for p in self.decls:
            self.values.setdefault(p.name, p.default)

    def __len__(self) -> int:
        return len(self.decls)

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    def decl(self, name: str) -> Param | None:
        return self._by_name.get(name)

    def index(self, name: str) -> int:
        return self._index[name]

    def by_index(self, i: int) -> Param | None:
        return self.decls[i] if 0 <= i < len(self.decls) else None

    def subscribe(self, fn: Listener) -> None:
        """Call ``fn(name, value)`` after every successful change."""
        self._listeners.append(fn)

    def set(self, name: str, value: Any) -> str | None:
        """Set a value after type and range checks. Returns None on success, else the reason
        (the stored value is then unchanged)."""
        p = self._by_name.get(name)
        if p is None:
            return f"unknown parameter {name}"
        try:
            value = p.coerce(value)
        except ValueError as e:
            return f"{name}: {e}"
        self.values[name] = value
        if value == p.default:
            self.changed.discard(name)
        else:
            self.changed.add(name)
        for fn in self._listeners:
            fn(name, value)
        return None

    def update(self, items: Iterable[tuple[str, Any]]) -> None:
        """Apply many values that are known to be valid (config load, persisted state)."""
        for name, value in items:
            err = self.set(name, value)
            if err:
                raise ValueError(err)
