"""Records shared by the core (model, sensors, control, commander, vehicle) and the I/O
layers (MAVLink, Zenoh, logs, CLI), and `VehicleView`: the one interface through which the
I/O layers drive and read a vehicle. No I/O here; all values in NED/FRD, SI units, sim time
in us.

The MAVLink handlers translate messages into `VehicleView` calls with these records and
turn the returned `Result` into ACKs/STATUSTEXTs; streams and logs read `VehicleState`,
the sensor samples and the other read-outs of `VehicleView`. `sitl.vehicle.Vehicle`
implements it; the I/O layers use nothing else of the vehicle.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, Protocol, Sequence

from sitl.readouts import (  # noqa: F401  (the read-out records, re-exported)
    AttitudeEstimate, BaroSample, BatteryReading, GeoFrame, GpsSample, ImuSample,
    MotorDiagnosis, NavEstimate, SensorView, Vec3)

if TYPE_CHECKING:  # annotations only: api stays import-free at run time
    from sitl.params import ParamStore

# MAV_FRAME values, in one table for the core (missions) and the MAVLink layer (commands,
# offboard, the mission protocol).
FRAME_GLOBAL_AMSL = (0, 5)       # GLOBAL, GLOBAL_INT: altitude AMSL [m]
FRAME_GLOBAL_REL = (3, 6)        # GLOBAL_RELATIVE_ALT(_INT): altitude above home [m]
FRAME_GLOBAL_TERRAIN = (10, 11)  # GLOBAL_TERRAIN_ALT(_INT): flat ground, so above home too
FRAME_LOCAL_NED, FRAME_LOCAL_OFFSET_NED, FRAME_BODY_NED, FRAME_BODY_OFFSET_NED = 1, 7, 8, 9


class Mode(enum.Enum):
    """PX4 flight modes. value = PX4 custom_mode = (main << 16) | (sub << 24)."""

    MANUAL = 1 << 16
    ALTCTL = 2 << 16
    POSCTL = 3 << 16
    ORBIT = (3 << 16) | (1 << 24)     # POSCTL.ORBIT, as PX4 reports its Orbit mode
    STABILIZED = 7 << 16
    TAKEOFF = (4 << 16) | (2 << 24)
    HOLD = (4 << 16) | (3 << 24)  # AUTO.LOITER
    MISSION = (4 << 16) | (4 << 24)
    RTL = (4 << 16) | (5 << 24)
    LAND = (4 << 16) | (6 << 24)
    FOLLOW_TARGET = (4 << 16) | (8 << 24)
    OFFBOARD = 6 << 16

    @property
    def main(self) -> int:
        return (self.value >> 16) & 0xFF

    @property
    def sub(self) -> int:
        return (self.value >> 24) & 0xFF

    @classmethod
    def from_main_sub(cls, main: int, sub: int) -> "Mode | None":
        for m in cls:
            if m.main == main and (m.sub == sub or (main != 4 and sub == 0)):
                return m
        if main == 4 and sub == 0:  # AUTO without a sub mode: PX4 treats it as Hold
            return cls.HOLD
        return None

    @classmethod
    def from_custom_mode(cls, custom_mode: int) -> "Mode | None":
        return cls.from_main_sub((custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF)


#: The mode a vehicle starts in (the commander's, and the boot HEARTBEAT's): PX4's Hold.
BOOT_MODE = Mode.HOLD


class LandedState(enum.IntEnum):
    """MAV_LANDED_STATE values, as EXTENDED_SYS_STATE carries them."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


class Severity(enum.IntEnum):
    """MAV_SEVERITY values."""

    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6
    DEBUG = 7


@dataclass(frozen=True)
class Result:
    """Outcome of a commander request. ``reason`` is human-readable (it becomes a
    STATUSTEXT when the request is refused). ``temporary`` marks a refusal that may succeed
    later (MAV_RESULT_TEMPORARILY_REJECTED rather than DENIED)."""

    ok: bool
    reason: str = ""
    temporary: bool = False

    @staticmethod
    def accept(reason: str = "") -> "Result":
        return Result(True, reason)

    @staticmethod
    def refuse(reason: str, temporary: bool = False) -> "Result":
        return Result(False, reason, temporary)


@dataclass(frozen=True)
class Event:
    """Something notable, published to STATUSTEXT, Zenoh ``events`` and the log.
    kind: short machine tag ("arm", "disarm", "mode", "takeoff", "landed", "crash",
    "fault", "mission_item_reached", "mission_complete", "failsafe", "refused", ...)."""

    t_us: int
    severity: Severity
    text: str
    kind: str = ""
    data: dict = field(default_factory=dict)


@dataclass
class MissionItem:
    """One MISSION_ITEM_INT as received; stored verbatim so downloads echo it exactly.
    x, y: lat/lon in degE7 for global frames (or local metres *1e4 for local frames, as
    MAVLink defines); z in metres in ``frame``."""

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    mission_type: int = 0


@dataclass
class OffboardSetpoint:
    """An offboard setpoint in local NED / FRD (None = not controlled).

    position_ned [m], velocity_ned [m/s], accel_ned [m/s^2], yaw [rad], yaw_rate [rad/s];
    or attitude q_frd_ned (w, x, y, z) with thrust in [0, 1]; or body_rates_frd [rad/s]
    with thrust in [0, 1]. ``t_us`` is the sim time it was received.
    """

    t_us: int
    position_ned: tuple[float, float, float] | None = None
    velocity_ned: tuple[float, float, float] | None = None
    accel_ned: tuple[float, float, float] | None = None
    yaw: float | None = None
    yaw_rate: float | None = None
    q_frd_ned: tuple[float, float, float, float] | None = None
    body_rates_frd: tuple[float, float, float] | None = None
    thrust: float | None = None


@dataclass
class VehicleState:
    """Ground truth of one vehicle at the MAVLink boundary, updated in place every tick.

    Frames: local NED around home, body FRD. Units: SI; angles in rad; time in us of sim
    time since the vehicle started (time_boot).
    """

    t_us: int = 0
    pos_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)        # [m]
    v_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)          # [m/s]
    q_frd_ned: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)  # w, x, y, z
    euler: tuple[float, float, float] = (0.0, 0.0, 0.0)          # roll, pitch, yaw [rad]
    omega_frd: tuple[float, float, float] = (0.0, 0.0, 0.0)      # [rad/s]
    accel_frd: tuple[float, float, float] = (0.0, 0.0, -9.81)    # specific force [m/s^2]
    lat_deg: float = 0.0
    lon_deg: float = 0.0
    alt_amsl: float = 0.0                                        # [m]
    f_cmd: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)     # [N] per motor
    f_actual: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # [N] per motor
    lam: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)       # applied Lambda
    on_ground: bool = True


class VehicleView(Protocol):
    """Everything the MAVLink node (sitl/mavlink), the Zenoh bridge and the logs
    (sitl/telemetry) may read and call on a vehicle; they use nothing else of it.
    `sitl.vehicle.Vehicle` implements it by delegating to its parts (commander, failsafe
    monitor, battery, model); its sensors are reached as `sensors` (a `SensorView`).

    Commands return a `Result` (a refusal says why). Link inputs take the wall time
    ``wall_s`` [s] (time.monotonic) of their arrival: clients send at wall-clock rates,
    and the core reads no clock itself.
    """

    # --- identity, time, ground truth, parameters, events
    @property
    def sysid(self) -> int: ...
    @property
    def t_us(self) -> int: ...                  # [us] sim time since start
    @property
    def state(self) -> VehicleState: ...        # ground truth, updated in place each tick
    @property
    def home(self) -> GeoFrame: ...             # origin of the local frame (spawn point)
    @property
    def params(self) -> "ParamStore": ...       # the parameter table (read, set, subscribe)
    def subscribe(self, fn: Callable[[Event], None]) -> None: ...

    # --- commands
    def arm(self, force: bool = False) -> Result: ...
    def disarm(self, force: bool = False) -> Result: ...
    def kill(self) -> Result: ...
    def set_mode(self, mode: Mode) -> Result: ...
    def takeoff(self, alt_rel: float | None = None) -> Result: ...   # [m] above home
    def land(self) -> Result: ...
    def rtl(self) -> Result: ...
    def hold(self) -> Result: ...
    def goto(self, n: float, e: float, d: float, yaw: float | None = None) -> Result: ...
    def set_speed(self, speed: float) -> Result: ...              # [m/s] horizontal
    def set_home(self, ned: Sequence[float]) -> Result: ...       # [m] local NED
    def set_fault(self, motor: int, lam: float, duration_s: float = 0.0) -> str | None: ...
    def mission_check(self, item: MissionItem) -> str | None: ...
    def mission_set(self, items: list[MissionItem]) -> Result: ...
    def mission_clear(self) -> Result: ...
    def mission_start(self, seq: int | None = None) -> Result: ...
    def mission_set_current(self, seq: int) -> Result: ...

    # --- inputs from the links (they also feed the link-loss failsafes)
    def offboard_setpoint(self, sp: OffboardSetpoint, wall_s: float) -> None: ...
    def manual_control(self, roll: float, pitch: float, yaw: float, throttle: float,
                       wall_s: float) -> None: ...
    def gcs_heartbeat(self, wall_s: float) -> None: ...
    def link_wall_time(self, wall_s: float) -> None: ...   # after each chunk of ticks

    # --- read-outs
    @property
    def mode(self) -> Mode: ...
    @property
    def armed(self) -> bool: ...
    @property
    def landed_state(self) -> LandedState: ...
    @property
    def home_ned(self) -> Vec3: ...              # [m] arming home in the local frame
    @property
    def prearm_ok(self) -> bool: ...
    @property
    def mission_items(self) -> Sequence[MissionItem]: ...
    @property
    def mission_current(self) -> int: ...
    @property
    def mission_state(self) -> int: ...          # MISSION_STATE
    @property
    def crashed(self) -> bool: ...               # latched until re-armed
    @property
    def crash_reason(self) -> str: ...
    def geofence_status(self) -> tuple[bool, bool]: ...   # (enabled, breached)
    @property
    def f_max(self) -> float: ...                # [N] one motor's maximum thrust
    @property
    def touchdown_speed(self) -> float: ...      # [m/s] worst ground contact since in the air
    def battery_reading(self) -> BatteryReading: ...
    def injected_failures(self) -> tuple[str, ...]: ...   # beyond motor effectiveness

    @property
    def sensors(self) -> SensorView: ...          # the vehicle's sensors, sampled on demand

    # --- the world and the diagnosis (issues 13, 14); defaults until those land
    @property
    def wind_ned(self) -> Vec3: ...               # [m/s] true wind at the vehicle, NED
    @property
    def diagnosis(self) -> MotorDiagnosis | None: ...   # None: no motor estimator running

    # --- issue 12: log topics ---
    # What the flight log (ULog) and the shell's `listener` show beside the state: the
    # controller's setpoints, the sticks and a few commander read-outs. Read-only.
    @property
    def attitude_setpoint(self) -> tuple[tuple[float, float, float, float], float]: ...
    # (q_sp (w, x, y, z) FRD -> NED, collective thrust [N]) of the attitude loop
    @property
    def rates_setpoint(self) -> Vec3: ...         # [rad/s] FRD, the rate loop's setpoint
    @property
    def trajectory_setpoint(self) -> tuple[float, ...]: ...
    # (x, y, z [m], vx, vy, vz [m/s], ax, ay, az [m/s^2], yaw [rad], yawspeed [rad/s]),
    # local NED, NaN = not controlled: what the flight task asks (PX4 trajectory_setpoint)
    @property
    def position_control_output(self) -> tuple[Vec3, Vec3]: ...
    # (velocity setpoint [m/s], acceleration setpoint [m/s^2]) NED of the position loop
    @property
    def sticks(self) -> tuple[float, float, float, float, int]: ...
    # (roll, pitch, yaw, throttle in [-1, 1], t_us received; -1: never)
    @property
    def armed_time_us(self) -> int: ...           # [us] sim time of the last arming
    @property
    def ftc_motor(self) -> int: ...               # 0, or the motor the rotor-loss mode flies without

    # --- issue 11: camera, gimbal, outputs; the landing sequence ---
    @property
    def payload(self) -> "PayloadView": ...       # the simulated camera and gimbal
    def mission_land_start(self) -> Result: ...   # MAV_CMD_DO_LAND_START


    # --- issue 13: wind estimate, sensor and system failure injection ---
    # (wind_ned [m/s] NED, var_horiz, var_vert [m^2/s^2]): the vehicle's own estimate
    def wind_estimate(self) -> tuple[Vec3, float, float]: ...
    # a FAILURE_UNIT / FAILURE_TYPE pair `sitl.failures.supported` accepts (OK clears);
    # value: GPS WRONG offset [m]; duration_s [s sim] (0: until cleared)
    def inject_failure(self, unit: int, ftype: int, value: float = 0.0,
                       duration_s: float = 0.0) -> None: ...
    def failure_type(self, unit: int) -> int: ...   # FAILURE_TYPE active on unit (0: none)
    def estimator_flags(self) -> int: ...           # ESTIMATOR_STATUS_FLAGS bits

    # --- issue 11: fence, rally, orbit, follow ---
    # Fence (MISSION_TYPE_FENCE) and rally points (MISSION_TYPE_RALLY): stored whole or not
    # at all; a refusal's reason is a sitl.mission.store.Rejection (its .field names the
    # field at fault). fence_status(): FENCE_STATUS (breached, count, FENCE_BREACH type,
    # t_ms of the last breach, FENCE_MITIGATE).
    def fence_check(self, item: MissionItem) -> str | None: ...
    def fence_set(self, items: list[MissionItem]) -> Result: ...
    def fence_clear(self) -> Result: ...
    @property
    def fence_items(self) -> Sequence[MissionItem]: ...
    def fence_status(self) -> tuple[bool, int, int, int, int]: ...
    def rally_check(self, item: MissionItem) -> str | None: ...
    def rally_set(self, items: list[MissionItem]) -> Result: ...
    def rally_clear(self) -> Result: ...
    @property
    def rally_items(self) -> Sequence[MissionItem]: ...
    # MAV_CMD_DO_ORBIT: radius [m] (+ clockwise), speed [m/s], ORBIT_YAW_BEHAVIOUR, centre
    # (n, e) [m local NED], d [m local NED]; None = the running orbit's value or the default
    def orbit(self, radius: float | None, speed: float | None, yaw_mode: int | None,
              centre_ne: tuple[float, float] | None, d: float | None) -> Result: ...
    # (radius [m] + clockwise, centre n, e, d [m local NED]) while orbiting, else None
    def orbit_status(self) -> tuple[float, float, float, float] | None: ...
    # FOLLOW_TARGET: the target at ned [m local NED], velocity [m/s] or None, arrival wall_s
    def follow_target(self, ned: Vec3, vel_ned: Vec3 | None, wall_s: float) -> None: ...


class PayloadView(Protocol):
    """The vehicle's camera, gimbal and spare output channels (`sitl.payload.Payload`).
    Angles in deg as MAVLink gives them (pitch + up, yaw + right, relative to the heading
    unless ``yaw_lock``); each photo is a "camera_image" `Event` (data: the Photo's
    fields: index, t_us, lat_deg, lon_deg, alt_amsl, alt_rel, pos_ned, q_ned, trigger)."""

    def capture(self, interval_s: float, count: int) -> Result: ...
    def stop_capture(self) -> Result: ...
    def trigger_distance(self, dist_m: float, now: bool) -> Result: ...
    def trigger_interval(self, interval_s: float) -> Result: ...
    def video(self, on: bool) -> Result: ...
    def camera_setting(self, mode: float | None = None, zoom: float | None = None,
                       focus: float | None = None) -> Result: ...
    def gimbal_angles(self, pitch_deg: float | None, yaw_deg: float | None,
                      yaw_lock: bool = False) -> Result: ...
    def gimbal_roi(self, ned: Sequence[float] | None) -> Result: ...
    def set_servo(self, n: int, pwm: float) -> Result: ...
    def set_actuators(self, values: Sequence[float]) -> Result: ...
    @property
    def camera(self): ...       # .status(t_us) -> CameraStatus (count, interval, video ...)
    @property
    def gimbal(self): ...       # .pitch, .yaw_rel [rad], .rate, .q_rel(), .limits(), .yaw_lock
    @property
    def outputs(self) -> list[int]: ...   # [us] PWM of output channels 5..16 (0: unset)


# --- named MAVLink constants shared by the vehicle, the MAVLink layer and the clients ---
FORCE_ARM_MAGIC = 21196  # p2 of MAV_CMD_COMPONENT_ARM_DISARM: arm/disarm bypassing checks (PX4)
