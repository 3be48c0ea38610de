"""More of the expectations (sitl/scenario/expect.py, split to keep each file short): the
photo checks and two geometry helpers.

``photos: {count: N, spacing: D, tol: T}``: exactly N photos (CAMERA_IMAGE_CAPTURED heard,
geotags in local NED from home); with ``spacing``, every two consecutive photos closer than
1.5 D (the same survey line) are D +- T metres apart (T default 1 m).
"""
from __future__ import annotations

import math


def seg_dist(px, py, ax, ay, bx, by) -> float:
    """Distance [m] of point p from segment a-b (2-D)."""
    dx, dy = bx - ax, by - ay
    L2 = dx * dx + dy * dy
    u = 0.0 if L2 == 0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / L2))
    return math.hypot(px - ax - u * dx, py - ay - u * dy)


def wrap180(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


def parse_photos(v, key: str, val) -> dict:
    """The ``photos`` expectation, validated (``v``: the scenario validator)."""
    val = val if isinstance(val, dict) else {"count": val}
    v.mapping(key, val, ("count", "spacing", "tol"), ())
    out = {"count": None, "spacing": None,
           "tol": v.num(f"{key}.tol", val.get("tol", 1.0), 0.0, open_lo=True)}
    if "count" in val:
        out["count"] = v.int_(f"{key}.count", val["count"], 0, 1_000_000)
    if "spacing" in val:
        out["spacing"] = v.num(f"{key}.spacing", val["spacing"], 0.0, open_lo=True)
    if out["count"] is None and out["spacing"] is None:
        raise v.err(key, "give count and/or spacing")
    out["max"] = out["tol"] if out["spacing"] is not None else out["count"]
    return out


def check_photos(a: dict, photos: list) -> tuple:
    """(ok, measured, limit, text) of the ``photos`` expectation on (t, n, e, alt, index)."""
    n = len(photos)
    parts, ok, measured = [], True, float(n)
    if a["count"] is not None:
        ok = n == a["count"]
        parts.append(f"{n} photos (expected {a['count']})")
    if a["spacing"] is not None:
        d = a["spacing"]
        gaps = [math.hypot(q[1] - p[1], q[2] - p[2]) for p, q in zip(photos, photos[1:])]
        near = [g for g in gaps if g < 1.5 * d]
        worst = max((abs(g - d) for g in near), default=math.nan)
        sp_ok = bool(near) and worst <= a["tol"]
        ok = ok and sp_ok
        measured = worst
        parts.append(f"spacing {d:g} m off by at most {worst:.2f} m (tolerance "
                     f"{a['tol']:g} m, {len(near)} gaps)" if near else "no photo spacing to judge")
    return ok, measured, a["max"], "; ".join(parts)
