"""Parameter declarations of the failsafe area (see sitl/params.py): the PX4 failsafes
(data-link loss, offboard loss, battery, geofence), the failure detector (flip), crash
detection, and the battery model's thresholds and constants.

Names, units, ranges and value meanings follow PX4 (commander_params.c,
failure_detector_params.c, geofence_params.c, battery_params.c) wherever PX4 has the
parameter. The battery's size and cell voltages (BAT1_N_CELLS, BAT1_CAPACITY,
BAT1_V_CHARGED, BAT1_V_EMPTY, BAT1_I_HOVER) are declared in the mavlink area; the model
that uses them is sitl/battery.py.

Config-only section ``battery:`` holds what PX4 has no parameter for (initial charge,
avionics current).
"""
from sitl.params import Param

# Value meanings, as PX4 documents them. This emulator has no RC, so the RC-based offboard
# loss actions (Position, Altitude, Stabilized) fall back to Hold, as PX4 does without RC.
NAV_DLL_ACT_CHOICES = (0, 1, 2, 3, 5, 6)      # Disabled, Hold, Return, Land, Terminate, Disarm
COM_OBL_RC_ACT_CHOICES = (0, 1, 2, 3, 4, 5, 6, 7)  # Pos, Alt, Stab, Return, Land, Hold, Term, Disarm
COM_LOW_BAT_ACT_CHOICES = (0, 2, 3)           # Warning, Land, Return
NAV_RCL_ACT_CHOICES = (0, 1, 2, 3, 5, 6)      # none (sticks centred), Hold, Return, Land, Term, Disarm
GF_ACTION_CHOICES = (0, 1, 2, 3, 4, 5)        # None, Warning, Hold, Return, Terminate, Land

PARAMS: list[Param] = [
    # --- data-link loss ------------------------------------------------------------------
    Param("COM_DL_LOSS_T", 10, "s", 5, 300,
          "GCS connection loss: seconds without a GCS HEARTBEAT before NAV_DLL_ACT triggers.",
          kind="int"),
    Param("NAV_DLL_ACT", 0, "", 0, 6,
          "GCS connection loss action: 0 disabled, 1 Hold, 2 Return, 3 Land, 5 terminate, "
          "6 disarm.", kind="int", choices=NAV_DLL_ACT_CHOICES),
    # --- offboard loss -------------------------------------------------------------------
    Param("COM_OF_LOSS_T", 1.0, "s", 0.0, 60.0,
          "Offboard loss: seconds without a setpoint in OFFBOARD before COM_OBL_RC_ACT triggers."),
    Param("COM_OBL_RC_ACT", 0, "", 0, 7,
          "Offboard loss action: 0 Position, 1 Altitude, 2 Stabilized (all three: Hold, no RC "
          "here), 3 Return, 4 Land, 5 Hold, 6 terminate, 7 disarm.",
          kind="int", choices=COM_OBL_RC_ACT_CHOICES),
    # --- manual-control loss (no RC here: MANUAL_CONTROL is the stick input) ---------------
    Param("COM_RC_LOSS_T", 0.5, "s", 0.0, 35.0,
          "Manual control loss: seconds without MANUAL_CONTROL in a stick-driven mode (MANUAL, "
          "STABILIZED, ALTCTL, POSCTL) before NAV_RCL_ACT triggers (also 1 s of wall time)."),
    Param("NAV_RCL_ACT", 2, "", 0, 6,
          "Manual control loss action: 0 none (sticks taken as centred), 1 Hold, 2 Return, "
          "3 Land, 5 terminate, 6 disarm.", kind="int", choices=NAV_RCL_ACT_CHOICES),
    Param("COM_RCL_EXCEPT", 0, "", 0, 7,
          "PX4's modes exempt from RC loss (bitmask: 1 Mission, 2 Hold, 4 Offboard). Accepted "
          "for PX4 scripts; no effect here: the loss is only judged in the stick-driven modes.",
          kind="int"),
    Param("COM_RC_IN_MODE", 3, "", 0, 4,
          "PX4's RC/joystick input selection. Accepted for PX4 scripts; no effect here: "
          "MANUAL_CONTROL is always the stick input (there is no RC).", kind="int"),
    # --- pre-arm checks this emulator does not have (accepted so PX4 scripts run) -----------
    Param("COM_ARM_WO_GPS", 1, "", 0, 2,
          "PX4: allow arming without GPS. No effect here (GPS is always valid).", kind="int"),
    Param("CBRK_SUPPLY_CHK", 0, "", 0, 894281,
          "PX4 circuit breaker of the power-supply check. No effect here.", kind="int"),
    Param("CBRK_USB_CHK", 197848, "", 0, 197848,
          "PX4 circuit breaker of the USB-link check (197848: off, as in PX4 SITL). No effect "
          "here.", kind="int"),
    Param("SYS_HAS_MAG", 1, "", 0, 2,
          "PX4: number of magnetometers expected. No effect here (the mag is simulated).",
          kind="int"),
    # --- battery -------------------------------------------------------------------------
    Param("BAT_LOW_THR", 0.15, "norm", 0.12, 0.5,
          "Remaining charge below which the battery is low (COM_LOW_BAT_ACT triggers)."),
    Param("BAT_CRIT_THR", 0.07, "norm", 0.05, 0.25,
          "Remaining charge below which the battery is critical (the vehicle lands)."),
    Param("BAT_EMERGEN_THR", 0.05, "norm", 0.03, 0.1,
          "Remaining charge below which the battery is an emergency (the vehicle lands)."),
    Param("COM_LOW_BAT_ACT", 0, "", 0, 3,
          "Action at low battery: 0 warning only, 2 Land, 3 Return (critical always lands).",
          kind="int", choices=COM_LOW_BAT_ACT_CHOICES),
    Param("BAT1_R_INTERNAL", 0.005, "Ohm", -1.0, 0.2,
          "Internal resistance per cell (voltage sag under load); negative: none."),
    # --- geofence ------------------------------------------------------------------------
    Param("GF_ACTION", 2, "", 0, 5,
          "Geofence breach action: 0 none, 1 warning, 2 Hold, 3 Return, 4 terminate, 5 Land.",
          kind="int", choices=GF_ACTION_CHOICES),
    Param("GF_MAX_HOR_DIST", 0.0, "m", 0.0, 10000.0,
          "Maximum horizontal distance from home (0: no horizontal fence)."),
    Param("GF_MAX_VER_DIST", 0.0, "m", 0.0, 1000.0,
          "Maximum height above home (0: no vertical fence)."),
    # --- failure detector (flip) and crash -------------------------------------------------
    Param("FD_FAIL_R", 60, "deg", 0, 180,
          "Roll beyond which the attitude counts as failed (0: check off); disarms.", kind="int"),
    Param("FD_FAIL_P", 60, "deg", 0, 180,
          "Pitch beyond which the attitude counts as failed (0: check off); disarms.", kind="int"),
    Param("FD_FAIL_R_TTRI", 0.3, "s", 0.02, 5.0,
          "Time roll must exceed FD_FAIL_R before the failure triggers."),
    Param("FD_FAIL_P_TTRI", 0.3, "s", 0.02, 5.0,
          "Time pitch must exceed FD_FAIL_P before the failure triggers."),
    Param("SIM_CRASH_SPD", 3.0, "m/s", 0.0, 100.0,
          "Touchdown faster than this vertical speed is a crash: disarm, stay down (0: off)."),

    # --- battery: model constants PX4 has no parameter for -------------------------------
    Param("soc_start", 1.0, "1", 0.0, 1.0,
          "State of charge at launch (1 = full).", section="battery"),
    Param("idle_current", 0.3, "A", 0.0, 100.0,
          "Current drawn by the avionics, armed or not, on top of the motors.",
          section="battery"),
]
