"""Fence and rally items for tests, from local north/east offsets [m] around a Home."""
from __future__ import annotations

from sitl.api import MissionItem
from sitl.mission.fence import (CIRCLE_IN, CIRCLE_OUT, FENCE_RETURN, MISSION_TYPE_FENCE,
                                MISSION_TYPE_RALLY, POLY_IN, POLY_OUT, RALLY_POINT)


def _ll(home, n: float, e: float) -> tuple[int, int]:
    lat, lon, _ = home.ned_to_lla(n, e, 0.0)
    return round(lat * 1e7), round(lon * 1e7)


def polygon(home, ne, inclusion: bool = True, seq0: int = 0, count: int | None = None):
    """Vertex items of one polygon (count: the vertex count written, default len(ne))."""
    out = []
    for i, (n, e) in enumerate(ne):
        x, y = _ll(home, n, e)
        out.append(MissionItem(seq0 + i, 6, POLY_IN if inclusion else POLY_OUT,
                               param1=float(count if count is not None else len(ne)),
                               x=x, y=y, z=0.0, mission_type=MISSION_TYPE_FENCE))
    return out


def circle(home, n, e, r, inclusion: bool = True, seq: int = 0):
    x, y = _ll(home, n, e)
    return MissionItem(seq, 6, CIRCLE_IN if inclusion else CIRCLE_OUT, param1=float(r), x=x,
                       y=y, z=0.0, mission_type=MISSION_TYPE_FENCE)


def return_point(home, n, e, alt=10.0, seq: int = 0):
    x, y = _ll(home, n, e)
    return MissionItem(seq, 6, FENCE_RETURN, x=x, y=y, z=alt, mission_type=MISSION_TYPE_FENCE)


def rally(home, n, e, alt=10.0, seq: int = 0):
    x, y = _ll(home, n, e)
    return MissionItem(seq, 6, RALLY_POINT, x=x, y=y, z=alt, mission_type=MISSION_TYPE_RALLY)


def renumber(items):
    for i, it in enumerate(items):
        it.seq = i
    return items
