"""Records shared by the core (model, control, commander, vehicle) and the I/O layers
(MAVLink, Zenoh, logs, CLI). No I/O here; all values in NED/FRD, SI units, sim time in us.

This is the explicit interface through which the MAVLink layer drives the vehicle:
handlers translate messages into `Commander` calls with these records and turn the
returned `Result` into ACKs/STATUSTEXTs; streams read `VehicleState`.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field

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
    STABILIZED = 7 << 16
    TAKEOFF = (4 << 16) | (2 << 24)
    HOLD = (4 << 16) | (3 << 24)  # AUTO.LOITER
    MISSION = (4 << 16) | (4 << 24)
    RTL = (4 << 16) | (5 << 24)
    LAND = (4 << 16) | (6 << 24)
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


# --- named MAVLink constants shared by the vehicle, the MAVLink layer and the clients (H5) ---
FORCE_ARM_MAGIC = 21196  # p2 of MAV_CMD_COMPONENT_ARM_DISARM: arm/disarm bypassing checks (PX4)
