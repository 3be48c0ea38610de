"""Validation helpers for the scenario and campaign files: each check returns the value or
raises `ScenarioError` naming the file, the key path and the reason."""
from __future__ import annotations

import math
from typing import Any

from sitl.config import ConfigError


class ScenarioError(ConfigError):
    """A scenario problem: ``str(e)`` = ``file: key: reason``."""


class Validator:
    """Checks bound to one file (its path names the file in every error)."""

    def __init__(self, path: str):
        self.path = path

    def err(self, key: str, reason: str) -> ScenarioError:
        return ScenarioError(self.path, key, reason)

    def num(self, key: str, v: Any, lo: float | None = None, hi: float | None = None,
            open_lo: bool = False) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.err(key, f"expected a number, got {v!r}")
        if lo is not None and (v < lo or (open_lo and v == lo)):
            raise self.err(key, f"{v!r} must be {'>' if open_lo else '>='} {lo:g}")
        if hi is not None and v > hi:
            raise self.err(key, f"{v!r} must be <= {hi:g}")
        return float(v)

    def int_(self, key: str, v: Any, lo: int, hi: int) -> int:
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise self.err(key, f"expected an integer in {lo}..{hi}, got {v!r}")
        return v

    def mapping(self, key: str, v: Any, allowed: tuple[str, ...],
                required: tuple[str, ...] = ()) -> dict:
        if not isinstance(v, dict):
            raise self.err(key, f"expected a mapping, got {type(v).__name__} {v!r}")
        for k in v:
            if k not in allowed:
                raise self.err(f"{key}.{k}", f"unknown key (known: {', '.join(allowed)})")
        for k in required:
            if k not in v:
                raise self.err(f"{key}.{k}", "required key missing")
        return v

    def motors(self, key: str, v: Any) -> tuple[int, ...]:
        items = v if isinstance(v, list) else [v]
        if not items:
            raise self.err(key, "expected a motor number 1..4 or a list of them")
        return tuple(self.int_(key, m, 1, 4) for m in items)
