"""The setpoint the commander hands to the controller each outer-loop step.

Semantics follow PX4's ``trajectory_setpoint``: local NED position [m], velocity [m/s],
acceleration [m/s^2] per axis, NaN meaning "not controlled on this axis" (position NaN ->
velocity control; velocity NaN as well -> acceleration feed-forward only), yaw [rad] (NaN:
keep the current heading) and yawspeed [rad/s] feed-forward. Attitude and body-rate
setpoints (offboard, STABILIZED) carry a collective thrust in [N].

One mutable record, updated in place (no per-tick allocation): each flight task owns one
and the commander copies the active task's into the controller's (`copy_from`).
"""
from __future__ import annotations

NAN = float("nan")

# kinds
OFF = 0          # disarmed: all motors stopped
IDLE = 1         # armed on the ground: motors at idle, no attitude control, integrators reset
TRAJECTORY = 2   # position/velocity/acceleration (NaN-masked) + yaw: the full cascade
ATTITUDE = 3     # q_frd_ned + collective thrust [N] (+ yawspeed feed-forward)
RATES = 4        # body rates FRD [rad/s] + collective thrust [N]

KIND_NAMES = {OFF: "off", IDLE: "idle", TRAJECTORY: "trajectory", ATTITUDE: "attitude",
              RATES: "rates"}


class Setpoint:
    __slots__ = ("kind", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "yaw", "yawspeed",
                 "qw", "qx", "qy", "qz", "thrust", "p", "q", "r", "landing", "in_air")

    def __init__(self) -> None:
        self.kind = OFF
        self.x = self.y = self.z = NAN                 # [m] NED
        self.vx = self.vy = self.vz = NAN              # [m/s] NED
        self.ax = self.ay = self.az = NAN              # [m/s^2] NED
        self.yaw = NAN                                 # [rad]
        self.yawspeed = 0.0                            # [rad/s]
        self.qw, self.qx, self.qy, self.qz = 1.0, 0.0, 0.0, 0.0   # FRD -> NED
        self.thrust = 0.0                              # [N] collective (ATTITUDE/RATES)
        self.p = self.q = self.r = 0.0                 # [rad/s] FRD
        self.landing = False   # descending to touch down: the land detector may trigger
        self.in_air = False    # integrators run only in the air (PX4 resets them landed)

    def trajectory(self, x=NAN, y=NAN, z=NAN, vx=NAN, vy=NAN, vz=NAN,
                   ax=NAN, ay=NAN, az=NAN, yaw=NAN, yawspeed=0.0) -> None:
        """Set a TRAJECTORY setpoint (all NED, NaN = uncontrolled)."""
        self.kind = TRAJECTORY
        self.x, self.y, self.z = x, y, z
        self.vx, self.vy, self.vz = vx, vy, vz
        self.ax, self.ay, self.az = ax, ay, az
        self.yaw, self.yawspeed = yaw, yawspeed

    def copy_from(self, o: "Setpoint") -> None:
        """Take over another record (a task's setpoint), all but ``in_air`` (the
        commander's own flag)."""
        self.kind = o.kind
        self.x, self.y, self.z = o.x, o.y, o.z
        self.vx, self.vy, self.vz = o.vx, o.vy, o.vz
        self.ax, self.ay, self.az = o.ax, o.ay, o.az
        self.yaw, self.yawspeed = o.yaw, o.yawspeed
        self.qw, self.qx, self.qy, self.qz = o.qw, o.qx, o.qy, o.qz
        self.thrust = o.thrust
        self.p, self.q, self.r = o.p, o.q, o.r
        self.landing = o.landing
