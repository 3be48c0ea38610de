"""Parameter declarations of the model area: the airframe (paper's Table 1 plus documented
defaults for what the paper leaves open), the rotor model, the integrator, the home point,
and the per-motor fault parameters."""
from sitl.params import Param

PARAMS: list[Param] = [
    Param("model", "full", "", None, None,
          "Dynamics: full Fossen form (eq. 46) or the paper's simplified form (eq. 52).",
          kind="enum", section="physics", choices=("full", "simplified")),
    Param("rate_hz", 1000, "Hz", 100, 10000, "Fixed RK4 integration rate.",
          kind="int", section="physics"),
    Param("mass", 0.5, "kg", 0.01, 100.0, "Vehicle mass m (Table 1).", section="vehicle"),
    Param("arm_length", 0.255, "m", 0.01, 5.0, "Arm length l (Table 1).", section="vehicle"),
    Param("ixx", 5.9e-3, "kg m^2", 1e-6, 100.0, "Moment of inertia Ixx (Table 1).", section="vehicle"),
    Param("iyy", 5.9e-3, "kg m^2", 1e-6, 100.0, "Moment of inertia Iyy (Table 1).", section="vehicle"),
    Param("izz", 1.16e-3, "kg m^2", 1e-6, 100.0, "Moment of inertia Izz (Table 1).", section="vehicle"),
    Param("g", 9.81, "m/s^2", 0.0, 30.0, "Gravitational acceleration (Table 1).", section="vehicle"),
    Param("home_lat", 47.397742, "deg", -90.0, 90.0, "Home latitude (WGS-84).", section="home"),
    Param("home_lon", 8.545594, "deg", -180.0, 180.0, "Home longitude (WGS-84).", section="home"),
    Param("home_alt", 488.0, "m", -500.0, 9000.0, "Home altitude AMSL.", section="home"),
] + [
    Param(f"SIM_MOT{i}_LAMBDA", 1.0, "1", 0.0, 1.0,
          f"Effectiveness lambda_{i} of motor {i} (1 healthy, 0 lost); applied on the next physics step.",
          persist=False)
    for i in (1, 2, 3, 4)
]
