"""Link table from the config: the two PX4-SITL default links plus ``mavlink.links``.

Defaults for instance i (PX4 SITL): GCS local 18570+i -> host:14550 (same remote port for
every instance), API local 14580+i -> host:14540+i. Extra entries:
    {mode: out, host: 127.0.0.1, port: 14600, local_port: 0, rates: {ATTITUDE: 10}}
    {mode: listen, port: 14650, host: 127.0.0.1}
    {name: gcs, rates: {GLOBAL_POSITION_INT: 5}}   # rates of a default link
    {name: api, enabled: false}                    # like mavlink.api: false
Errors name the file, the key (``mavlink.links[2].port``) and the reason.
"""
from __future__ import annotations

import math

from sitl.config import ConfigError
from sitl.mavlink.transport import LinkSpec, bind_socket, is_loopback

_KEYS = {"name", "mode", "host", "port", "local_port", "rates", "enabled"}


def _rates(raw, cfg, key: str) -> dict[str, float]:
    from sitl.mavlink.streams import BY_NAME
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ConfigError(cfg.path, key, "expected a mapping MESSAGE: Hz")
    out = {}
    for name, hz in raw.items():
        if name not in BY_NAME:
            raise ConfigError(cfg.path, f"{key}.{name}",
                              f"unknown stream (known: {', '.join(sorted(BY_NAME))})")
        if isinstance(hz, bool) or not isinstance(hz, (int, float)) or not math.isfinite(hz) \
                or hz < 0 or hz > 1000:
            raise ConfigError(cfg.path, f"{key}.{name}", f"rate must be 0..1000 Hz, got {hz!r}")
        out[name] = float(hz)
    return out


def _port(v, cfg, key: str, allow_zero: bool = False) -> int:
    lo = 0 if allow_zero else 1
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= 65535:
        raise ConfigError(cfg.path, key, f"expected a port {lo}..65535, got {v!r}")
    return v


def link_specs(cfg, instance: int) -> list[LinkSpec]:
    sec = cfg.section("mavlink")
    host = sec["host"]
    allow_remote = sec["allow_remote"]
    if not allow_remote and not is_loopback(host):
        raise ConfigError(cfg.path, "mavlink.host",
                          f"{host!r} is not a loopback address (set mavlink.allow_remote)")
    default = {}
    if sec["gcs"]:
        default["gcs"] = LinkSpec("gcs", host, sec["gcs_local_base"] + instance,
                                  (host, sec["gcs_remote_port"]))
    if sec["api"]:
        default["api"] = LinkSpec("api", host, sec["api_local_base"] + instance,
                                  (host, sec["api_remote_base"] + instance))
    extra: list[LinkSpec] = []
    for k, e in enumerate(sec["links"]):
        key = f"mavlink.links[{k}]"
        if not isinstance(e, dict):
            raise ConfigError(cfg.path, key, "expected a mapping")
        unknown = set(e) - _KEYS
        if unknown:
            raise ConfigError(cfg.path, f"{key}.{sorted(unknown)[0]}", "unknown key")
        name = e.get("name")
        rates = _rates(e.get("rates"), cfg, f"{key}.rates")
        if name in ("gcs", "api"):
            if e.get("enabled", True) is False:
                default.pop(name, None)
            elif name in default:
                default[name].rates.update(rates)
            continue
        mode = e.get("mode")
        h = e.get("host", "127.0.0.1")
        if not isinstance(h, str) or (not allow_remote and not is_loopback(h)):
            raise ConfigError(cfg.path, f"{key}.host",
                              f"{h!r} is not a loopback address (set mavlink.allow_remote)")
        if e.get("enabled", True) is False:
            continue
        lname = str(name) if name else f"link{k}"
        if mode == "out":
            port = _port(e.get("port"), cfg, f"{key}.port")
            local = _port(e.get("local_port", 0), cfg, f"{key}.local_port", allow_zero=True)
            bind = "127.0.0.1" if is_loopback(h) else "0.0.0.0"
            extra.append(LinkSpec(lname, bind, local, (h, port), rates))
        elif mode == "listen":
            port = _port(e.get("port"), cfg, f"{key}.port")
            extra.append(LinkSpec(lname, h, port, None, rates))
        else:
            raise ConfigError(cfg.path, f"{key}.mode", f"expected out or listen, got {mode!r}")
    return list(default.values()) + extra


def bind_links(cfg, instance: int) -> list:
    """The bound sockets of the links of ``instance`` (for ``MavlinkNode(sockets=...)``):
    the app binds every port before it touches anything on disk. OSError names the link."""
    out: list = []
    try:
        for spec in link_specs(cfg, instance):
            out.append(bind_socket(spec))
    except BaseException:
        for sock in out:
            sock.close()
        raise
    return out
