"""The commander's geofence, rally point, Orbit and Follow Me requests, and `Geo`, the
one owner of their state: the stored fence and rally points (sitl/mission/fence.py), the
breach monitor (sitl/commander/geofence.py), the followed target's estimate and the last
orbit request (sitl/control/orbit.py, follow.py). A part of `sitl.commander.Commander`
(a mixin, as `MissionRequests`), kept apart to keep the commander short.

Refusals are `Result`s whose reason is a `sitl.mission.store.Rejection` (a str naming
the item, with the field at fault), so the mission protocol can pick its MAV_MISSION_RESULT.
"""
from __future__ import annotations

import math

from sitl.api import MissionItem, Mode, Result
from sitl.commander.geofence import FenceStatus, GeofenceMonitor, arm_refusal
from sitl.control.flight_task import stopping_point
from sitl.control.follow import TargetTrack
from sitl.control.orbit import (DEFAULT_RADIUS, DEFAULT_SPEED, YAW_UNCHANGED, OrbitRequest,
                                OrbitTask)
from sitl.failsafe import Action, apply as apply_failsafe
from sitl.mission.fence import FenceStore, RallyStore, check_fence_item, check_rally_item
from sitl.mission.store import Rejection

MIN_ORBIT_RADIUS = 1.0     # [m] PX4's smallest orbit
MIN_ORBIT_HEIGHT = 1.0     # [m] above home: an orbit lower than this would fly into the ground


class Geo:
    """Owner of the fence, the rally points, the breach monitor, the followed target and
    the last orbit request. home: frames.Home (the local frame's fixed origin)."""

    def __init__(self, home) -> None:
        self.fence = FenceStore(home)
        self.rally = RallyStore(home)
        self.monitor = GeofenceMonitor()
        self.target = TargetTrack()
        self.orbit: OrbitRequest | None = None


class GeoRequests:
    """Needs of the host: geo (Geo), params, lim, dt, state, t_us, armed, landed, mode,
    task, emit, set_mode, goto, _refuse."""

    fence_items = property(lambda self: self.geo.fence.items)
    rally_items = property(lambda self: self.geo.rally.items)

    # --- fence and rally points
    def fence_check(self, item: MissionItem) -> Rejection | None:
        return check_fence_item(item)

    def rally_check(self, item: MissionItem) -> Rejection | None:
        return check_rally_item(item)

    def _refuse_upload(self, what: str, why: Rejection) -> Result:
        return self._refuse(Rejection(f"{what} rejected: {why}", why.field))

    def fence_set(self, items: list[MissionItem]) -> Result:
        """Store a whole fence (all or nothing)."""
        why = self.geo.fence.replace(items)
        if why:
            return self._refuse_upload("Geofence", why)
        self.geo.monitor.reset()
        return Result.accept()

    def fence_clear(self) -> Result:
        return self.fence_set([])

    def rally_set(self, items: list[MissionItem]) -> Result:
        why = self.geo.rally.replace(items)
        return self._refuse_upload("Rally points", why) if why else Result.accept()

    def rally_clear(self) -> Result:
        return self.rally_set([])

    def fence_status(self) -> FenceStatus:
        return self.geo.monitor.status(self.geo.fence)

    def fence_arm_refusal(self) -> str | None:
        return arm_refusal(self.geo.fence, self.params, self.state)

    def geofence_step(self) -> None:
        """The outer-loop breach check, right after the physics step: report and act."""
        st = self.state
        if st is None or not self.geo.fence.has_areas:
            return
        in_air = self.armed and not self.landed
        for fs in self.geo.monitor.step(self.t_us, st, in_air, self.geo.fence, self.params,
                                        self.lim, self.dt):
            self.emit(fs.severity, fs.text, fs.event_kind, failsafe=fs.kind)
            if fs.action == Action.HOLD:      # stop ahead, never turn back to a past point
                x, y, z = stopping_point(self.lim, st)
                if not self.goto(x, y, z).ok:
                    self.land()
            else:
                apply_failsafe(fs, self)

    # --- Orbit
    def orbit(self, radius: float | None, speed: float | None, yaw_mode: int | None,
              centre_ne: tuple[float, float] | None, d: float | None) -> Result:
        """MAV_CMD_DO_ORBIT. radius [m] (+ clockwise, - counter-clockwise), speed [m/s]
        tangential, yaw_mode ORBIT_YAW_BEHAVIOUR, centre (n, e) [m local NED], d [m local
        NED]; None: the running orbit's value, else the default (MC_ORBIT_YAW_MOD, the
        current position and altitude)."""
        if not self.armed or self.landed:
            return self._refuse("Orbit denied: vehicle not in the air", temporary=True)
        task = self.task if self.mode == Mode.ORBIT else None
        prev = task.req if isinstance(task, OrbitTask) else None
        vals = [v for v in (radius, speed, d) if v is not None]
        vals += list(centre_ne or ())
        if not all(math.isfinite(v) for v in vals):
            return self._refuse("Orbit denied: parameters not finite")
        cw = prev.clockwise if prev else True
        r = prev.radius if prev else DEFAULT_RADIUS
        if radius is not None:
            r, cw = abs(radius), radius >= 0.0
        r_max = self.params["MC_ORBIT_RAD_MAX"]
        if not MIN_ORBIT_RADIUS <= r <= r_max:
            return self._refuse(f"Orbit denied: radius {r:g} m not in "
                                f"[{MIN_ORBIT_RADIUS:g}, {r_max:g}]")
        v = prev.speed if prev else DEFAULT_SPEED
        if speed is not None:
            if speed == 0.0:
                return self._refuse("Orbit denied: speed 0")
            v, cw = abs(speed), cw if speed > 0 else not cw
        if yaw_mode is None or yaw_mode == YAW_UNCHANGED:
            ym = prev.yaw_mode if prev else int(self.params["MC_ORBIT_YAW_MOD"])
        elif 0 <= yaw_mode < YAW_UNCHANGED:
            ym = int(yaw_mode)
        else:
            return self._refuse(f"Orbit denied: yaw behaviour {yaw_mode} unknown")
        n0, e0, d0 = self.state.pos_ned
        cn, ce = centre_ne if centre_ne is not None else ((prev.n, prev.e) if prev else (n0, e0))
        dz = d if d is not None else (prev.d if prev else d0)
        if dz > self.home_ned[2] - MIN_ORBIT_HEIGHT:
            return self._refuse(f"Orbit denied: altitude {self.home_ned[2] - dz:.1f} m above "
                                f"home is below {MIN_ORBIT_HEIGHT:g} m")
        req = OrbitRequest(cn, ce, dz, r, cw, v, ym)
        if prev is not None:
            task.change(req)
            return Result.accept()
        self.geo.orbit = req
        r = self.set_mode(Mode.ORBIT)
        self.geo.orbit = None          # taken by the task, or refused: never kept for later
        return r

    def orbit_status(self) -> tuple[float, float, float, float] | None:
        """(radius [m] + clockwise, centre n, e, d [m local NED]) while orbiting, else None."""
        task = self.task
        return task.status() if self.mode == Mode.ORBIT and isinstance(task, OrbitTask) else None

    def orbit_task(self, prev) -> OrbitTask:
        """The task of Mode.ORBIT: the last request, or a default orbit around here."""
        q = self.geo.orbit
        if q is None:
            n, e, d = self.state.pos_ned
            q = OrbitRequest(n, e, d, DEFAULT_RADIUS, True, DEFAULT_SPEED,
                             int(self.params["MC_ORBIT_YAW_MOD"]))
        self.geo.orbit = None
        return OrbitTask(q)

    # --- Follow Me
    def follow_target(self, ned: tuple[float, float, float],
                      vel_ned: tuple[float, float, float] | None, wall_s: float | None) -> None:
        """A FOLLOW_TARGET position [m local NED] (velocity [m/s] or None) received now."""
        if not all(math.isfinite(x) for x in ned):
            return
        if vel_ned is not None and not all(math.isfinite(x) for x in vel_ned):
            vel_ned = None
        self.geo.target.measure(self.t_us, ned, vel_ned, self.params["FLW_TGT_RS"], wall_s)

    def follow_wall_time(self, wall_s: float) -> None:
        self.geo.target.wall_now = wall_s
