"""The commander's mode table: for each PX4 flight mode, the guard to enter it, the guard
to arm in it, the flight task that flies it and whether that task flies from the ground.

Guards take (commander, mode) and return None or the reason for refusing; a task factory
takes (commander, prev), prev being the trajectory state (`Shaper`) the new task
continues from; ``on_ground`` takes the commander. Where to add a mode: a row here (and a
task in sitl/control/tasks.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Protocol

from sitl.api import Mode, VehicleState
from sitl.control.flight_task import FlightTask, Limits, Sticks, stopping_point
from sitl.control.follow import FollowTask
from sitl.control.tasks import GotoTask, LandTask, ManualTask, OffboardTask, RtlTask
from sitl.control.trajectory import Shaper
from sitl.mission.store import MissionStore
from sitl.mission.executor import MissionTask

MODE_NAMES = {Mode.MANUAL: "Manual", Mode.ALTCTL: "Altitude", Mode.POSCTL: "Position",
              Mode.STABILIZED: "Stabilized", Mode.TAKEOFF: "Takeoff", Mode.HOLD: "Hold",
              Mode.MISSION: "Mission", Mode.RTL: "Return", Mode.LAND: "Land",
              Mode.OFFBOARD: "Offboard", Mode.ORBIT: "Orbit",
              Mode.FOLLOW_TARGET: "Follow Target"}
OFFBOARD_FRESH_US = 500_000     # a setpoint stream (> 2 Hz) must be running to enter OFFBOARD
MAX_ARM_TILT = math.radians(30.0)
MAX_ARM_RATE = 0.5              # [rad/s]


class CommanderView(Protocol):
    """What the table's functions read of the commander (sitl.commander.Commander)."""
    params: object                  # ParamStore
    lim: Limits
    state: VehicleState | None      # of the latest update
    t_us: int                       # [us] sim time of the latest update
    sticks: Sticks
    last_setpoint_us: int | None    # [us] sim time of the latest offboard setpoint
    mission: MissionStore
    takeoff_alt: float | None       # [m] of the latest takeoff request (None: MIS_TAKEOFF_ALT)
    task: FlightTask | None
    mode: Mode
    failsafe: "FailsafeView"
    geo: object                     # sitl.commander.geo.Geo (fence, rally, target, orbit)

    @property
    def landed(self) -> bool: ...
    def sticks_lost(self) -> bool: ...
    def fence_arm_refusal(self) -> str | None: ...
    def orbit_task(self, prev: Shaper) -> FlightTask: ...


class FailsafeView(Protocol):
    """What the commander reads of the failsafe monitor (sitl.failsafe.FailsafeMonitor):
    setpoint streams live in wall time (clients send at wall rates, sparse in sim time at
    --speed 20), and the manual-control loss rule (its action is the monitor's; we centre)."""
    setpoint_wall_alive: bool

    def manual_lost(self, t_us: int, last_sticks_us: int | None) -> bool: ...


Guard = Callable[[CommanderView, Mode], "str | None"]


# --- guards ---------------------------------------------------------------------------
def no_guard(c: CommanderView, mode: Mode) -> str | None:
    return None


def sticks_guard(c: CommanderView, mode: Mode) -> str | None:
    # the same rule as the loss failsafe (COM_RC_LOSS_T, or live in wall time)
    return "no manual control input" if c.sticks_lost() else None


def throttle_low_guard(c: CommanderView, mode: Mode) -> str | None:
    return sticks_guard(c, mode) or (None if c.sticks.throttle < -0.8 or not c.landed
                                     else "throttle not at minimum")


def mission_guard(c: CommanderView, mode: Mode) -> str | None:
    return None if c.mission.flyable() else "no valid mission"


def not_armable(c: CommanderView, mode: Mode) -> str | None:
    return f"{MODE_NAMES[mode]} mode is not armable"


def in_air_guard(c: CommanderView, mode: Mode) -> str | None:
    return "vehicle not in the air" if c.landed else None


def offboard_guard(c: CommanderView, mode: Mode) -> str | None:
    t = c.last_setpoint_us
    ok = t is not None and (c.t_us - t <= OFFBOARD_FRESH_US or c.failsafe.setpoint_wall_alive)
    return None if ok else "no offboard setpoint stream"


# --- task factories -------------------------------------------------------------------
def hold_task(c: CommanderView, prev: Shaper) -> FlightTask:
    x, y, z = stopping_point(c.lim, c.state)
    return GotoTask(x, y, z, prev.yaw)


def takeoff_task(c: CommanderView, prev: Shaper) -> FlightTask:
    alt = c.takeoff_alt if c.takeoff_alt is not None else c.params["MIS_TAKEOFF_ALT"]
    x, y, _ = c.state.pos_ned
    return GotoTask(x, y, -alt, prev.yaw, v_z=c.lim.tko_speed, done_when_reached=True)


def land_task(c: CommanderView, prev: Shaper) -> FlightTask:
    return LandTask()


def rtl_task(c: CommanderView, prev: Shaper) -> FlightTask:
    return RtlTask()


def orbit_task(c: CommanderView, prev: Shaper) -> FlightTask:
    return c.orbit_task(prev)


def follow_task(c: CommanderView, prev: Shaper) -> FlightTask:
    return FollowTask(c.geo.target)


def mission_task(c: CommanderView, prev: Shaper) -> FlightTask:
    return MissionTask()


def offboard_task(c: CommanderView, prev: Shaper) -> FlightTask:
    return OffboardTask()


def stab_task(c: CommanderView, prev: Shaper) -> FlightTask:
    return ManualTask("stab")


def alt_task(c: CommanderView, prev: Shaper) -> FlightTask:
    return ManualTask("alt")


def pos_task(c: CommanderView, prev: Shaper) -> FlightTask:
    return ManualTask("pos")


# --- flying from the ground (else the motors idle while landed) ------------------------
def always(c: CommanderView) -> bool:
    return True


def never(c: CommanderView) -> bool:
    return False


def throttle_up(c: CommanderView) -> bool:
    return c.sticks.throttle > 0.3


def task_taking_off(c: CommanderView) -> bool:
    return c.task.taking_off


@dataclass(frozen=True)
class ModeSpec:
    enter_guard: Guard
    arm_guard: Guard
    make_task: Callable[[CommanderView, Shaper], FlightTask]
    on_ground: Callable[[CommanderView], bool]


TABLE: dict[Mode, ModeSpec] = {
    Mode.MANUAL: ModeSpec(sticks_guard, throttle_low_guard, stab_task, always),
    Mode.STABILIZED: ModeSpec(sticks_guard, throttle_low_guard, stab_task, always),
    Mode.ALTCTL: ModeSpec(sticks_guard, sticks_guard, alt_task, throttle_up),
    Mode.POSCTL: ModeSpec(sticks_guard, sticks_guard, pos_task, throttle_up),
    Mode.HOLD: ModeSpec(no_guard, no_guard, hold_task, never),
    Mode.TAKEOFF: ModeSpec(no_guard, no_guard, takeoff_task, always),
    Mode.MISSION: ModeSpec(mission_guard, mission_guard, mission_task, task_taking_off),
    Mode.RTL: ModeSpec(no_guard, not_armable, rtl_task, never),
    Mode.LAND: ModeSpec(no_guard, not_armable, land_task, never),
    Mode.OFFBOARD: ModeSpec(offboard_guard, offboard_guard, offboard_task, always),
    Mode.ORBIT: ModeSpec(in_air_guard, not_armable, orbit_task, never),
    Mode.FOLLOW_TARGET: ModeSpec(in_air_guard, not_armable, follow_task, never),
}


def prearm_refusal(c: CommanderView) -> str | None:
    """None if arming now would pass the pre-arm checks (the mode's arm guard, level and
    still), else the reason."""
    why = TABLE[c.mode].arm_guard(c, c.mode) or c.fence_arm_refusal()
    if why:
        return why
    st = c.state
    if st is not None:
        roll, pitch, _ = st.euler
        if max(abs(roll), abs(pitch)) > MAX_ARM_TILT:
            return "vehicle not level"
        if math.sqrt(sum(w * w for w in st.omega_frd)) > MAX_ARM_RATE:
            return "vehicle is moving"
    return None
