"""Parameter declarations of the control area (see sitl/params.py): the PX4 multicopter
cascade (mc_rate_control, mc_att_control, mc_pos_control, flight-task limits) under PX4's
names and units, plus this project's own: the paper's adaptive altitude law (CTL_ALT_*)
and the loop rates (config section ``control``).

PX4 meanings kept: rate-loop outputs are normalised torques in [-1, 1] (1 = the largest
torque the airframe can make about that axis: l*f_max roll/pitch, 2*d*f_max yaw); thrust
limits MPC_THR_MIN/MAX are fractions of the total maximum thrust 4*f_max; angles in
degrees, rates in deg/s as PX4 declares them. Gains are tuned for the default vehicle
(Table 1, f_max 2.45 N) rather than copied from PX4's defaults for a 1.5 kg frame.
"""
from sitl.params import Param


def _rate(axis: str, short: str, p: float, i: float, d: float, ilim: float) -> list[Param]:
    return [
        Param(f"MC_{axis}RATE_P", p, "1/(rad/s)", 0.0, 5.0,
              f"{axis.title()} rate P gain (normalised torque per rad/s of rate error)."),
        Param(f"MC_{axis}RATE_I", i, "1/rad", 0.0, 20.0,
              f"{axis.title()} rate I gain (corrects steady offsets such as a weak motor)."),
        Param(f"MC_{axis}RATE_D", d, "s/rad", 0.0, 1.0,
              f"{axis.title()} rate D gain (on the measured rate)."),
        Param(f"MC_{axis}RATE_FF", 0.0, "1/(rad/s)", 0.0, 5.0,
              f"{axis.title()} rate feed-forward gain."),
        Param(f"MC_{axis}RATE_K", 1.0, "1", 0.01, 5.0,
              f"{axis.title()} rate controller gain multiplying P, I and D."),
        Param(f"MC_{short}_INT_LIM", ilim, "1", 0.0, 1.0,
              f"{axis.title()} rate integrator limit (normalised torque)."),
    ]


PARAMS: list[Param] = [
    # --- rate loop (mc_rate_control) ----------------------------------------------------
    *_rate("ROLL", "RR", 0.20, 0.60, 0.0020, 0.5),
    *_rate("PITCH", "PR", 0.20, 0.60, 0.0020, 0.5),
    *_rate("YAW", "YR", 1.0, 0.3, 0.0, 0.5),
    Param("MC_ROLLRATE_MAX", 220.0, "deg/s", 0.0, 1800.0, "Maximum roll rate setpoint."),
    Param("MC_PITCHRATE_MAX", 220.0, "deg/s", 0.0, 1800.0, "Maximum pitch rate setpoint."),
    Param("MC_YAWRATE_MAX", 200.0, "deg/s", 0.0, 1800.0, "Maximum yaw rate setpoint."),
    # --- attitude loop (mc_att_control) -------------------------------------------------
    Param("MC_ROLL_P", 6.5, "1/s", 0.0, 20.0, "Roll angle P gain (rate setpoint per rad of error)."),
    Param("MC_PITCH_P", 6.5, "1/s", 0.0, 20.0, "Pitch angle P gain (rate setpoint per rad of error)."),
    Param("MC_YAW_P", 3.0, "1/s", 0.0, 10.0,
          "Yaw angle P gain; its ratio to MC_ROLL_P also weights yaw in the tilt-prioritised error."),
    Param("MPC_YAWRAUTO_MAX", 45.0, "deg/s", 0.0, 360.0,
          "Maximum yaw rate in autonomous modes (limits the yaw setpoint slew)."),
    Param("MPC_MAN_Y_MAX", 150.0, "deg/s", 0.0, 400.0, "Yaw rate at full yaw stick."),
    Param("MPC_MAN_TILT_MAX", 35.0, "deg", 0.0, 90.0, "Tilt at full roll/pitch stick (STABILIZED, ALTCTL)."),
    # --- position / velocity loop (mc_pos_control) --------------------------------------
    Param("MPC_XY_P", 0.95, "1/s", 0.0, 5.0, "Horizontal position P gain (velocity per m of error)."),
    Param("MPC_Z_P", 1.0, "1/s", 0.0, 5.0, "Vertical position P gain (velocity per m of error)."),
    Param("MPC_XY_VEL_P_ACC", 1.8, "1/s", 0.0, 20.0, "Horizontal velocity P gain (m/s^2 per m/s)."),
    Param("MPC_XY_VEL_I_ACC", 0.4, "1/s^2", 0.0, 60.0, "Horizontal velocity I gain."),
    Param("MPC_XY_VEL_D_ACC", 0.2, "1", 0.0, 2.0, "Horizontal velocity D gain."),
    Param("MPC_Z_VEL_P_ACC", 4.0, "1/s", 0.0, 20.0, "Vertical velocity P gain (m/s^2 per m/s)."),
    Param("MPC_Z_VEL_I_ACC", 2.0, "1/s^2", 0.0, 20.0, "Vertical velocity I gain."),
    Param("MPC_Z_VEL_D_ACC", 0.0, "1", 0.0, 2.0, "Vertical velocity D gain."),
    Param("MPC_THR_MIN", 0.12, "norm", 0.05, 1.0,
          "Minimum collective thrust in flight (fraction of 4 f_max); also the armed ground idle."),
    Param("MPC_THR_MAX", 1.0, "norm", 0.0, 1.0, "Maximum collective thrust (fraction of 4 f_max)."),
    Param("MPC_THR_XY_MARG", 0.3, "norm", 0.0, 0.5,
          "Horizontal thrust margin kept while vertical control has priority (fraction of max)."),
    # --- limits (flight tasks) ----------------------------------------------------------
    Param("MPC_XY_VEL_MAX", 12.0, "m/s", 0.0, 20.0, "Maximum horizontal velocity (all modes)."),
    Param("MPC_XY_CRUISE", 5.0, "m/s", 0.0, 20.0, "Horizontal cruise speed in autonomous modes."),
    Param("MPC_VEL_MANUAL", 10.0, "m/s", 0.0, 20.0, "Horizontal velocity at full stick in POSCTL."),
    Param("MPC_Z_VEL_MAX_UP", 3.0, "m/s", 0.5, 8.0, "Maximum climb rate (all modes)."),
    Param("MPC_Z_VEL_MAX_DN", 1.5, "m/s", 0.5, 4.0, "Maximum descent rate (all modes)."),
    Param("MPC_Z_V_AUTO_UP", 3.0, "m/s", 0.5, 8.0, "Climb rate in autonomous modes."),
    Param("MPC_Z_V_AUTO_DN", 1.5, "m/s", 0.5, 4.0, "Descent rate in autonomous modes."),
    Param("MPC_TILTMAX_AIR", 45.0, "deg", 20.0, 89.0, "Maximum tilt in the air (all modes)."),
    Param("MPC_ACC_HOR", 3.0, "m/s^2", 2.0, 15.0, "Horizontal acceleration in autonomous modes."),
    Param("MPC_ACC_HOR_MAX", 5.0, "m/s^2", 2.0, 15.0, "Horizontal acceleration in POSCTL."),
    Param("MPC_ACC_UP_MAX", 4.0, "m/s^2", 2.0, 15.0, "Upward acceleration limit."),
    Param("MPC_ACC_DOWN_MAX", 3.0, "m/s^2", 2.0, 15.0, "Downward acceleration limit."),
    Param("MPC_TKO_SPEED", 1.5, "m/s", 1.0, 5.0,
          "Climb rate of takeoffs below MPC_LAND_ALT1 (MPC_Z_V_AUTO_UP above it)."),
    Param("MPC_LAND_SPEED", 0.7, "m/s", 0.6, 2.0, "Descent rate at touchdown (below MPC_LAND_ALT2)."),
    Param("MPC_LAND_ALT1", 10.0, "m", 0.0, 122.0,
          "Height above home below which the landing descent slows from MPC_Z_V_AUTO_DN."),
    Param("MPC_LAND_ALT2", 5.0, "m", 0.0, 122.0,
          "Height above home below which the landing descent is MPC_LAND_SPEED."),
    Param("MPC_HOLD_DZ", 0.1, "1", 0.0, 1.0, "Stick deadzone within which POSCTL/ALTCTL hold."),
    Param("MPC_XY_MAN_EXPO", 0.6, "1", 0.0, 1.0, "Roll/pitch stick expo in POSCTL."),
    Param("MPC_Z_MAN_EXPO", 0.6, "1", 0.0, 1.0, "Throttle stick expo in POSCTL/ALTCTL."),
    Param("MPC_YAW_EXPO", 0.6, "1", 0.0, 1.0, "Yaw stick expo."),
    # --- this project: the paper's adaptive altitude law (MODEL.md item 11) ---------------
    Param("CTL_ALT_MODE", 0, "", 0, 1,
          "Altitude loop: 0 PX4 cascade (position P -> velocity PID), 1 the paper's adaptive "
          "backstepping law with projection.", kind="int", choices=(0, 1)),
    Param("CTL_ALT_C1", 2.0, "1/s", 0.1, 20.0, "Adaptive law: gain c_z1 on the altitude error e_z1."),
    Param("CTL_ALT_C2", 3.0, "1/s", 0.1, 20.0, "Adaptive law: gain c_z2 on the error e_z2."),
    Param("CTL_ALT_RHO", 0.05, "s/m^2", 0.0, 5.0, "Adaptive law: adaptation rate rho of theta1_hat."),
    Param("CTL_ALT_TH_MIN", 0.3, "1", 0.05, 1.0,
          "Adaptive law: lower projection bound of theta1_hat (collective effectiveness)."),
    Param("CTL_ALT_TH_MAX", 1.5, "1", 1.0, 5.0,
          "Adaptive law: upper projection bound of theta1_hat."),
    # --- this project: rotor-loss fault-tolerant mode (sitl/control/ftc.py) -------------
    Param("CTL_FTC_MODE", 0, "", 0, 3,
          "Rotor loss: 0 off (the cascade as PX4); 1 and 2 give up yaw and spin on the other "
          "three rotors (Mueller & D'Andrea relaxed hover + LQR) once a rotor is lost in "
          "flight: 1 perfect detection (the applied Lambda is read), 2 detected from the rate "
          "response (moment residual); 3 allocates with the estimated effectiveness "
          "f = (B diag(lam_hat))^-1 u and flies the rotor-loss controller while a lam_hat is "
          "below the hover-with-yaw bound (FD_FTC_MARG) or the moment residual of 2 names "
          "a lost rotor.", kind="int", choices=(0, 1, 2, 3)),
    # --- loop rates (config only) -------------------------------------------------------
    Param("pos_rate_hz", 50, "Hz", 10, 1000,
          "Commander and position/velocity loop rate (must divide the physics rate).",
          kind="int", section="control"),
    Param("att_rate_hz", 250, "Hz", 10, 10000,
          "Attitude loop rate (must divide the physics rate).", kind="int", section="control"),
    Param("rate_rate_hz", 0, "Hz", 0, 10000,
          "Body-rate loop and allocation rate; 0 = every physics step.", kind="int",
          section="control"),
]
