"""Parameter declarations of the geofence, Orbit and Follow Me area (see sitl/params.py),
under PX4's names, units and defaults (geofence_params.c, FlightTaskOrbit's
flight_task_orbit_params.c, follow_target_params.c). GF_ACTION, GF_MAX_HOR_DIST and
GF_MAX_VER_DIST are declared by the failsafe area.
"""
from sitl.params import Param

PARAMS: list[Param] = [
    # --- geofence ------------------------------------------------------------------------
    Param("GF_PREDICT", 1, "", 0, 1,
          "Pre-emptive geofence: also breach when the point where the vehicle would stop "
          "braking at MPC_ACC_HOR lies outside the fence, so Hold stops at the fence.",
          kind="int", choices=(0, 1)),
    # --- Orbit ---------------------------------------------------------------------------
    Param("MC_ORBIT_RAD_MAX", 1000.0, "m", 1.0, 10000.0,
          "Largest orbit radius MAV_CMD_DO_ORBIT accepts."),
    Param("MC_ORBIT_YAW_MOD", 0, "", 0, 4,
          "Orbit heading when DO_ORBIT leaves it open: 0 front to the centre, 1 initial "
          "heading, 2 uncontrolled, 3 tangent to the circle, 4 RC (no sticks: initial).",
          kind="int", choices=(0, 1, 2, 3, 4)),
    # --- Follow Me (AUTO.FOLLOW_TARGET) ---------------------------------------------------
    Param("FLW_TGT_HT", 8.0, "m", 1.0, 1000.0,
          "Follow Me: height above home (FLW_TGT_ALT_M 0/1) or above the target (2)."),
    Param("FLW_TGT_DST", 8.0, "m", 1.0, 1000.0,
          "Follow Me: horizontal distance to the target."),
    Param("FLW_TGT_FA", 180.0, "deg", -180.0, 180.0,
          "Follow Me: angle from the target's course, clockwise (0 in front, 90 right, "
          "180 behind)."),
    Param("FLW_TGT_ALT_M", 0, "", 0, 2,
          "Follow Me altitude mode: 0 constant height above home, 1 above terrain (flat: "
          "the same), 2 track the target's altitude.", kind="int", choices=(0, 1, 2)),
    Param("FLW_TGT_MAX_VEL", 5.0, "m/s", 0.0, 20.0,
          "Follow Me: fastest tangential speed while swinging round the target to a new "
          "angle."),
    Param("FLW_TGT_RS", 0.1, "", 0.0, 1.0,
          "Follow Me target estimator: lower trusts each FOLLOW_TARGET position more "
          "(more responsive, more noise)."),
]
