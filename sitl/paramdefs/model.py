"""Parameter declarations of the model area: the airframe (paper's Table 1 plus documented
defaults for what the paper leaves open), the rotor model, the integrator, the home point,
and the per-motor fault parameters.

Frames: the physics core uses N-W-Up (inertial) and F-L-U (body); ``vehicle.cg_*`` are
F-L-U body coordinates of the centre of gravity relative to the body origin O_B (the
geometric centre, where the motor arms meet). Inertia is about the centre of gravity, in
the sign convention of eq. 13 (``I = [[Ixx, -Ixy, -Ixz], [-Ixy, Iyy, -Iyz], [-Ixz, -Iyz, Izz]]``).
"""
from sitl.params import Param

# Thrust-to-weight 2 for the Table 1 vehicle: f_max = 2 * m g / 4 = 2.4525 N per motor.
_F_MAX = 2.0 * 0.5 * 9.81 / 4.0
# Rotor: an 8-inch propeller (r = 0.1 m, A = pi r^2) in sea-level air; C_T puts hover at
# ~505 rad/s (4800 rpm); C_Q follows from the paper's d = C_Q r / C_T = 2.4e-3 m.
_RADIUS = 0.1
_AREA = 0.031415926535897934
_C_T = 0.0125
_C_Q = 2.4e-3 * _C_T / _RADIUS

PARAMS: list[Param] = [
    # --- physics -----------------------------------------------------------------------
    Param("model", "full", "", None, None,
          "Dynamics: full Fossen form (eq. 46) or the paper's simplified form (eq. 52).",
          kind="enum", section="physics", choices=("full", "simplified")),
    Param("rate_hz", 250, "Hz", 100, 10000, "Fixed integration rate (of `integrator`).",
          kind="int", section="physics"),
    Param("integrator", "rk2", "", None, None,
          "Fixed-step integrator: the midpoint rule RK2 (two stages; over the square mission "
          "at 500 Hz within 0.06 mm / 0.001 deg of 10 kHz RK4, the bound being 1 mm / "
          "0.1 deg: docs/integrator.md) or classic RK4 (four stages).",
          kind="enum", section="physics", choices=("rk4", "rk2")),
    # --- vehicle (Table 1 and what it leaves open) ---------------------------------------
    Param("mass", 0.5, "kg", 0.01, 100.0, "Vehicle mass m (Table 1).", section="vehicle"),
    Param("arm_length", 0.255, "m", 0.01, 5.0, "Arm length l (Table 1).", section="vehicle"),
    Param("ixx", 5.9e-3, "kg m^2", 1e-6, 100.0, "Moment of inertia Ixx about the CG (Table 1).",
          section="vehicle"),
    Param("iyy", 5.9e-3, "kg m^2", 1e-6, 100.0, "Moment of inertia Iyy about the CG (Table 1).",
          section="vehicle"),
    Param("izz", 1.16e-3, "kg m^2", 1e-6, 100.0,
          "Moment of inertia Izz about the CG (Table 1; unusually small, kept as printed).",
          section="vehicle"),
    Param("ixy", 0.0, "kg m^2", -100.0, 100.0, "Product of inertia Ixy (eq. 13 sign convention).",
          section="vehicle"),
    Param("ixz", 0.0, "kg m^2", -100.0, 100.0, "Product of inertia Ixz (eq. 13 sign convention).",
          section="vehicle"),
    Param("iyz", 0.0, "kg m^2", -100.0, 100.0, "Product of inertia Iyz (eq. 13 sign convention).",
          section="vehicle"),
    Param("d", 2.4e-3, "m", 1e-6, 1.0,
          "Yaw-torque to thrust ratio d of a rotor (Table 1); d = C_Q r / C_T.", section="vehicle"),
    Param("g", 9.81, "m/s^2", 0.0, 30.0, "Gravitational acceleration (Table 1).", section="vehicle"),
    Param("k_t", 0.1, "N s/m", 0.0, 100.0,
          "Linear translational drag coefficient k_t (Stokes), force -k_t v_B.", section="vehicle"),
    Param("k_r", 1.0e-3, "N m s/rad", 0.0, 10.0,
          "Linear rotational drag coefficient k_r (Stokes), moment -k_r omega_B.", section="vehicle"),
    Param("cg_x", 0.0, "m", -1.0, 1.0, "Centre of gravity offset r_g, x (forward) in F-L-U.",
          section="vehicle"),
    Param("cg_y", 0.0, "m", -1.0, 1.0, "Centre of gravity offset r_g, y (left) in F-L-U.",
          section="vehicle"),
    Param("cg_z", 0.0, "m", -1.0, 1.0, "Centre of gravity offset r_g, z (up) in F-L-U.",
          section="vehicle"),
    # --- motors and rotors ---------------------------------------------------------------
    Param("model", "rotor", "", None, None,
          "Actuator model: 'rotor' (speed lag, f = C_T rho A r^2 w^2, eq. 39/43) or 'direct' "
          "(thrust applied as commanded, yaw torque d f).",
          kind="enum", section="motor", choices=("rotor", "direct")),
    Param("f_max", _F_MAX, "N", 0.01, 1000.0,
          "Maximum thrust per motor (default: thrust-to-weight 2 for Table 1).", section="motor"),
    Param("time_constant", 0.02, "s", 0.001, 1.0,
          "First-order lag of rotor speed behind its command (rotor model).", section="motor"),
    Param("c_t", _C_T, "1", 1e-6, 1.0, "Rotor thrust coefficient C_T (eq. 39).", section="motor"),
    Param("c_q", _C_Q, "1", 1e-8, 1.0,
          "Rotor drag-torque coefficient C_Q (eq. 43); must satisfy C_Q r / C_T = vehicle.d.",
          section="motor"),
    Param("radius", _RADIUS, "m", 0.005, 2.0, "Rotor radius r.", section="motor"),
    Param("disc_area", _AREA, "m^2", 1e-5, 20.0, "Rotor disc area A (default pi r^2).",
          section="motor"),
    Param("air_density", 1.225, "kg/m^3", 0.1, 2.0, "Air density rho (ISA sea level).",
          section="motor"),
    # --- home ----------------------------------------------------------------------------
    Param("home_lat", 47.397742, "deg", -89.0, 89.0, "Home latitude (WGS-84).", section="home"),
    Param("home_lon", 8.545594, "deg", -180.0, 180.0, "Home longitude (WGS-84).", section="home"),
    Param("home_alt", 488.0, "m", -500.0, 9000.0, "Home altitude AMSL (ground level).",
          section="home"),
] + [
    Param(f"SIM_MOT{i}_LAMBDA", 1.0, "1", 0.0, 1.0,
          f"Effectiveness lambda_{i} of motor {i} (1 healthy, 0 lost); applied on the next physics step.",
          persist=False)
    for i in (1, 2, 3, 4)
]
