"""The flight-task interface (the role of PX4's FlightTask: activate / update /
getTrajectorySetpoint): what a task may read, what it returns.

A task is driven by the commander through three calls, each given a read-only
`TaskContext` and returning a tuple of `TaskEvent`s (usually `NO_EVENTS`):

- ``activate(ctx, prev)``: the task becomes active; ``prev`` is the trajectory state to
  continue from (a `Shaper`; the task copies it into its own ``traj``, never keeps it);
- ``update(ctx)``: one outer-loop step; the task writes its own setpoint record ``sp``
  (its getTrajectorySetpoint) and its own ``traj``;
- ``on_landed(ctx)``: the commander's land detector fired while the task ran.

A task never writes the commander, the context or the mission: what it wants changed
(an item reached, a mission complete, a speed change, "done, hold here") comes back as
events, which the commander applies. Local NED [m], yaw [rad]; heights up (h = -z).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from sitl.control.setpoint import Setpoint
from sitl.control.trajectory import Shaper

NAN = math.nan


class Limits:
    """Cached parameter values used by the tasks (refreshed on every param change)."""

    def __init__(self, params, m: float, g: float, f_max: float) -> None:
        self.m, self.g, self.f_max = m, g, f_max      # [kg], [m/s^2], [N] per motor
        self.refresh(params)

    def refresh(self, p) -> None:
        self.cruise = p["MPC_XY_CRUISE"]
        self.xy_vel_max = p["MPC_XY_VEL_MAX"]
        self.acc_hor = p["MPC_ACC_HOR"]
        self.acc_hor_max = p["MPC_ACC_HOR_MAX"]
        self.vel_manual = p["MPC_VEL_MANUAL"]
        self.v_up = p["MPC_Z_V_AUTO_UP"]
        self.v_dn = p["MPC_Z_V_AUTO_DN"]
        self.v_up_max = p["MPC_Z_VEL_MAX_UP"]
        self.v_dn_max = p["MPC_Z_VEL_MAX_DN"]
        self.acc_up = p["MPC_ACC_UP_MAX"]
        self.acc_dn = p["MPC_ACC_DOWN_MAX"]
        self.tko_speed = p["MPC_TKO_SPEED"]
        self.land_speed = p["MPC_LAND_SPEED"]
        self.land_alt1 = p["MPC_LAND_ALT1"]
        self.land_alt2 = p["MPC_LAND_ALT2"]
        self.yawrate_auto = math.radians(p["MPC_YAWRAUTO_MAX"])
        self.yawrate_man = math.radians(p["MPC_MAN_Y_MAX"])
        self.tilt_man = math.radians(p["MPC_MAN_TILT_MAX"])
        self.dz = p["MPC_HOLD_DZ"]
        self.expo_xy = p["MPC_XY_MAN_EXPO"]
        self.expo_z = p["MPC_Z_MAN_EXPO"]
        self.expo_yaw = p["MPC_YAW_EXPO"]
        self.thr_min = p["MPC_THR_MIN"]
        self.thr_max = p["MPC_THR_MAX"]
        self.alt_rad = p["NAV_MC_ALT_RAD"]


class Sticks:
    """Latest manual-control input: roll, pitch (+ = forward), yaw (+ = right), throttle
    (-1 min .. +1 max), each in [-1, 1]; t_us when received (sim time)."""

    def __init__(self) -> None:
        self.roll = self.pitch = self.yaw = 0.0
        self.throttle = -1.0
        self.t_us = -1

    def set(self, roll: float, pitch: float, yaw: float, throttle: float, t_us: int) -> None:
        """New input, limited to [-1, 1]; not finite -> centred (throttle: minimum)."""
        self.roll, self.pitch, self.yaw = _clip1(roll), _clip1(pitch), _clip1(yaw)
        self.throttle = _clip1(throttle) if math.isfinite(throttle) else -1.0
        self.t_us = t_us

    def centre(self) -> None:
        """Stale input never keeps steering (throttle centred: hold the altitude)."""
        self.roll = self.pitch = self.yaw = self.throttle = 0.0


def _clip1(v: float) -> float:
    return 0.0 if not math.isfinite(v) else max(-1.0, min(1.0, v))


class TaskContext:
    """What a task may read (filled by the commander before each call; read-only to tasks).

    st: VehicleState (NED/FRD); dt: outer-loop period [s]; lim: `Limits`; params: the
    ParamStore (read); home: frames.Home (geodetic origin of the local frame); home_ned:
    home [m, local NED]; landed: the commander's land detector; sticks: `Sticks`;
    offboard: the latest OffboardSetpoint; speed_override: DO_CHANGE_SPEED [m/s] (NaN:
    MPC_XY_CRUISE); mission_items: the stored mission; mission_seq: the item a mission task
    starts at; mission_jumps: DO_JUMP item -> jumps made so far; sp: the setpoint the controller got last (a new task starts its own record
    from it); rally_ned: the rally points [m, local NED] (Return's safe points besides home)."""
    __slots__ = ("st", "dt", "lim", "params", "home", "home_ned", "landed", "sticks",
                 "offboard", "speed_override", "mission_items", "mission_seq", "mission_jumps",
                 "sp", "rally_ned")

    def __init__(self, lim: Limits, params, home, dt: float, sp: Setpoint) -> None:
        self.st = None
        self.dt = dt
        self.lim, self.params, self.home, self.sp = lim, params, home, sp
        self.home_ned = (0.0, 0.0, 0.0)
        self.landed = True
        self.sticks = Sticks()
        self.offboard = None
        self.speed_override = NAN
        self.mission_items: list = []
        self.mission_seq = 0
        self.mission_jumps: dict = {}
        self.rally_ned: tuple = ()

    @property
    def speed(self) -> float:
        """Auto-mode horizontal cruise speed [m/s]: a DO_CHANGE_SPEED / reposition speed
        (or MPC_XY_CRUISE), never above MPC_XY_VEL_MAX, as PX4's FlightTaskAuto clamps it."""
        L = self.lim
        v = L.cruise if math.isnan(self.speed_override) else self.speed_override
        return v if v < L.xy_vel_max else L.xy_vel_max

    def with_speed(self, speed_override: float) -> "TaskContext":
        """A copy with another speed override (a mission's DO_CHANGE_SPEED takes effect on
        the step it is read, before the commander applies the event)."""
        c = TaskContext.__new__(TaskContext)
        for k in TaskContext.__slots__:
            setattr(c, k, getattr(self, k))
        c.speed_override = speed_override
        return c


@dataclass(frozen=True, slots=True)
class TaskEvent:
    """What a task asks the commander to apply. kind: "item_reached" (a NAV item, seq),
    "item_done" (a DO item, seq), "speed" (value [m/s]), "mission_started" (seq),
    "jump" (DO_JUMP seq taken, to item ``value``), "action" (carry out DO item seq: home,
    camera, gimbal, outputs),
    "mission_complete", "done" (the task is finished: hold at ``target`` = (n, e, d, yaw))."""
    kind: str
    seq: int = -1
    value: float = NAN
    target: tuple[float, float, float, float] | None = None


NO_EVENTS: tuple[TaskEvent, ...] = ()


class FlightTask:
    """Base of the tasks: its own trajectory state ``traj`` and setpoint record ``sp``."""
    taking_off = False       # MAV_LANDED_STATE_TAKEOFF while this task runs
    # sp.landing also means MAV_LANDED_STATE_LANDING: true of the auto landings (Land, the
    # land legs of Return and missions); PX4 reports IN_AIR in the manual modes and in
    # Offboard, whose descents the land detector watches all the same
    reports_landing = True
    keeps_trajectory = True  # its traj is a shaped trajectory the next task may continue

    def __init__(self) -> None:
        self.traj = Shaper()
        self.sp = Setpoint()

    def activate(self, ctx: TaskContext, prev: Shaper) -> tuple[TaskEvent, ...]:
        """Start from the previous trajectory state and the last setpoint (no jump)."""
        self.traj.copy_from(prev)
        self.sp.copy_from(ctx.sp)
        self.sp.landing = False
        return NO_EVENTS

    def update(self, ctx: TaskContext) -> tuple[TaskEvent, ...]:
        raise NotImplementedError

    def on_landed(self, ctx: TaskContext) -> tuple[TaskEvent, ...]:
        return NO_EVENTS


class LegTask(FlightTask):
    """A task flown as a sequence of legs (sub-tasks, e.g. RTL's climb, return, descend,
    land): its ``traj`` and ``sp`` are the current leg's; each new leg continues from the
    last one's trajectory (`_to`)."""

    def __init__(self) -> None:
        self.leg: FlightTask | None = None
        self._traj, self._sp = Shaper(), Setpoint()

    traj = property(lambda self: self.leg.traj if self.leg is not None else self._traj)
    sp = property(lambda self: self.leg.sp if self.leg is not None else self._sp)

    def activate(self, ctx: TaskContext, prev: Shaper) -> tuple[TaskEvent, ...]:
        self.leg = None
        self._traj.copy_from(prev)
        self._sp.copy_from(ctx.sp)
        self._sp.landing = False
        return NO_EVENTS

    def _to(self, ctx: TaskContext, leg: FlightTask | None) -> None:
        """Fly ``leg`` next (None: no leg, keep the trajectory state)."""
        prev = self.traj
        self.leg = leg
        if leg is not None:
            leg.activate(ctx, prev)
        else:
            self._traj.copy_from(prev)


def stopping_point(lim: Limits, st) -> tuple[float, float, float]:
    """Where the vehicle comes to rest braking at MPC_ACC_HOR (MPC_ACC_DOWN_MAX
    vertically) from its current velocity [m, local NED]."""
    x, y, z = st.pos_ned
    vx, vy, vz = st.v_ned
    v = math.hypot(vx, vy)
    k = v / (2.0 * lim.acc_hor) if v > 0.0 else 0.0
    kz = abs(vz) / (2.0 * lim.acc_dn)
    return x + vx * k, y + vy * k, z + vz * kz
