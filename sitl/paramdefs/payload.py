"""Parameter declarations of the payload area (sitl/payload): the simulated camera and
gimbal. PX4 names where PX4 has the parameter (MNT_RANGE_*); SIM_* for
what only the simulation has (slew rate, shortest photo interval)."""
from sitl.params import Param

PARAMS: list[Param] = [
    Param("MNT_RANGE_PITCH", 180.0, "deg", 1.0, 720.0,
          "Gimbal pitch range (the gimbal reaches +-half of it), reported in "
          "GIMBAL_MANAGER_INFORMATION."),
    Param("MNT_RANGE_YAW", 360.0, "deg", 1.0, 720.0,
          "Gimbal yaw range relative to the vehicle (+-half of it)."),
    Param("SIM_GMB_RATE", 90.0, "deg/s", 1.0, 720.0,
          "Slew rate of the simulated gimbal on each axis (how fast it follows a new "
          "pitch/yaw setpoint)."),
    Param("SIM_CAM_MIN_INT", 0.3, "s", 0.0, 10.0,
          "Shortest time between two photos of the simulated camera (a trigger sooner is "
          "skipped)."),
]
