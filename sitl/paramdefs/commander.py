"""Parameter declarations of the commander area (see sitl/params.py): arming, takeoff,
landing and land detection, RTL and missions, under PX4's names, units and defaults
(commander_params.c, navigator's mission/rtl params, land_detector_params.c).

Offboard loss (COM_OF_LOSS_T, COM_OBL_RC_ACT) is declared by the failsafe area; the
commander reads those values when they exist.
"""
from sitl.params import Param

PARAMS: list[Param] = [
    Param("MIS_TAKEOFF_ALT", 2.5, "m", 0.0, 80.0,
          "Takeoff altitude above home of AUTO.TAKEOFF (MAV_CMD_NAV_TAKEOFF without altitude)."),
    Param("RTL_RETURN_ALT", 60.0, "m", 0.0, 150.0,
          "RTL: climb to at least this height above home before returning."),
    Param("RTL_MIN_DIST", 10.0, "m", 0.5, 100.0,
          "RTL: within this horizontal distance of home the return altitude follows the cone "
          "RTL_CONE_ANG instead of RTL_RETURN_ALT."),
    Param("RTL_CONE_ANG", 45, "deg", 0, 90,
          "RTL: half-angle of the return-altitude cone over home (0: always RTL_RETURN_ALT).",
          kind="int", choices=(0, 25, 45, 65, 80, 90)),
    Param("RTL_DESCEND_ALT", 30.0, "m", 2.0, 100.0,
          "RTL: height above home at which the vehicle stops descending over home before landing."),
    Param("RTL_LAND_DELAY", 0.0, "s", -1.0, 300.0,
          "RTL: hover time at RTL_DESCEND_ALT before landing (-1: stay there, do not land)."),
    Param("COM_DISARM_LAND", 2.0, "s", -1.0, 20.0,
          "Disarm this long after landing is detected (-1: never auto-disarm)."),
    Param("COM_DISARM_PRFLT", 10.0, "s", -1.0, 20.0,
          "Disarm this long after arming if the vehicle has not taken off (-1: never)."),
    Param("NAV_ACC_RAD", 2.0, "m", 0.05, 200.0,
          "Default horizontal acceptance radius of a mission waypoint."),
    Param("NAV_MC_ALT_RAD", 0.8, "m", 0.05, 200.0,
          "Vertical acceptance radius of a mission waypoint or takeoff."),
    Param("MIS_YAWMODE", 1, "", 0, 3,
          "Mission heading: 0 as the waypoint says, 1 towards the next waypoint, 2 towards home, "
          "3 away from home (a yaw given in the item always wins).",
          kind="int", choices=(0, 1, 2, 3)),
    Param("LNDMC_TRIG_TIME", 0.6, "s", 0.1, 10.0,
          "Land detector: time the landed conditions must hold (split over its three stages)."),
    Param("LNDMC_Z_VEL_MAX", 0.25, "m/s", 0.1, 10.0,
          "Land detector: vertical speed below which the vehicle may be landed."),
]
