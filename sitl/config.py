"""Vehicle config loading and validation against the declaration table.

A config file is a YAML mapping. ``params:`` holds MAVLink parameter values by name; every
other top-level key is a section of config-only entries (``vehicle:``, ``motor:`` ...).
Unknown sections or keys, wrong types and out-of-range values are errors that name the
file, the key and the reason; nothing starts on an invalid config.
"""
from __future__ import annotations

import copy
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from sitl import paramdefs
from sitl.params import Param

REPO_ROOT = Path(__file__).resolve().parent.parent
# The repo's configs/default.yaml (source checkout, editable install); an installed wheel
# carries the same file as sitl/data/default.yaml (a link to it in the repo).
DEFAULT_CONFIG = REPO_ROOT / "configs" / "default.yaml"
if not DEFAULT_CONFIG.is_file():
    DEFAULT_CONFIG = Path(__file__).resolve().parent / "data" / "default.yaml"


class ConfigError(Exception):
    """A config problem: ``str(e)`` is one line naming the file, the key and the reason."""

    def __init__(self, file: str | Path, key: str, reason: str):
        self.file, self.key, self.reason = str(file), key, reason
        super().__init__(f"{self.file}: {key}: {reason}")


@dataclass
class Config:
    """A validated config: every declared entry has a value (from the file or its default).

    ``values`` maps dotted keys (``vehicle.mass``) to values; ``params`` maps MAVLink param
    names to their initial values.
    """

    path: str
    values: dict[str, Any] = field(default_factory=dict)
    params: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, key: str) -> Any:
        return self.values[key]

    def section(self, name: str) -> dict[str, Any]:
        """All entries of one section, keyed by their short name (read at construction,
        never on a hot path)."""
        pre = name + "."
        return {k[len(pre):]: v for k, v in self.values.items() if k.startswith(pre)}


def deep_merge(base: dict, over: dict) -> dict:
    """Return ``base`` updated recursively with ``over`` (mappings merge, the rest replaces)."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads ``1e-3`` and ``1.0e9`` as floats (YAML 1.2 style);
    PyYAML's YAML 1.1 resolver would return them as strings."""


# The same with libyaml's parser when PyYAML has it (~10x faster: a campaign run reads
# configs several times); its errors are reported by re-reading with `_Loader`.
_FastLoader = type("_FastLoader", (yaml.CSafeLoader,), {}) if yaml.__with_libyaml__ else None

for _cls in (_Loader, _FastLoader):
    if _cls is not None:
        _cls.add_implicit_resolver(
            "tag:yaml.org,2002:float",
            re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                        |\.[0-9_]+(?:[eE][-+][0-9]+)?
                        |[-+]?\.(?:inf|Inf|INF)
                        |\.(?:nan|NaN|NAN))$""", re.X),
            list("-+0123456789."))


def read_yaml(path: str | Path) -> dict:
    """Read a YAML mapping or raise ConfigError naming the file."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise ConfigError(p, "(file)", f"cannot read: {e.strerror or e}") from None
    try:
        try:
            data = yaml.load(text, Loader=_FastLoader or _Loader)
        except yaml.YAMLError:
            if _FastLoader is None:
                raise
            data = yaml.load(text, Loader=_Loader)   # the error as PyYAML words it
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark else "(file)"
        raise ConfigError(p, where, f"invalid YAML: {getattr(e, 'problem', e)}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(p, "(top level)", "expected a mapping of sections")
    return data


def validate(data: dict, source: str | Path,
             decls: tuple[Param, ...] = paramdefs.ALL) -> Config:
    """Validate a raw mapping against the declarations; fill defaults."""
    by_key = {p.key: p for p in decls}
    sections = {p.section for p in decls if p.section is not None}
    cfg = Config(path=str(source))
    for p in decls:
        if p.section is None:
            cfg.params[p.name] = p.default
        else:
            cfg.values[p.key] = copy.deepcopy(p.default)
    for sec, body in data.items():
        if not isinstance(sec, str) or (sec != "params" and sec not in sections):
            known = ", ".join(sorted(sections | {"params"}))
            raise ConfigError(source, str(sec), f"unknown section (known: {known})")
        if body is None:
            continue
        if not isinstance(body, dict):
            raise ConfigError(source, sec, "expected a mapping")
        for name, raw in body.items():
            key = f"{sec}.{name}"
            p = by_key.get(key)
            if p is None:
                raise ConfigError(source, key, "unknown key")
            try:
                value = p.coerce(raw)
            except ValueError as e:
                raise ConfigError(source, key, str(e)) from None
            if p.section is None:
                cfg.params[p.name] = value
            else:
                cfg.values[key] = value
    return cfg


def load_config(path: str | Path | None = None, overrides: dict | None = None) -> Config:
    """Load ``path`` (default ``configs/default.yaml``), apply ``overrides`` (a mapping of the
    same shape, e.g. from a scenario file) and validate the result."""
    path = Path(path) if path is not None else DEFAULT_CONFIG
    data = read_yaml(path)
    if overrides:
        data = deep_merge(data, overrides)
    return validate(data, path)
