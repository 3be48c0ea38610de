"""Parameter declarations of the wind (sitl/model/wind.py): the SIM_WIND_* MAVLink
parameters (ArduPilot's names: PX4 has none), changeable in flight, and the config-only
``wind:`` section."""
from sitl.params import Param

PARAMS: list[Param] = [
    Param("SIM_WIND_SPD", 0.0, "m/s", 0.0, 50.0,
          "Steady wind speed (0: still air).", persist=False),
    Param("SIM_WIND_DIR", 0.0, "deg", 0.0, 360.0,
          "Direction the steady wind blows FROM, clockwise from north.", persist=False),
    Param("SIM_WIND_DIR_Z", 0.0, "deg", -90.0, 90.0,
          "Elevation of the steady wind (> 0: the air rises; vertical = SPD sin DIR_Z).",
          persist=False),
    Param("SIM_WIND_TURB", 0.0, "m/s", 0.0, 30.0,
          "Dryden turbulence intensity W20, the wind at 20 ft (MIL-F-8785C: light 7.7, "
          "moderate 15.4, severe 23.1; sigma_w = 0.1 W20); 0: none.", persist=False),
    # a discrete 1-cos gust (MIL-F-8785C) on demand: the shape first, then the speed
    Param("SIM_WIND_G_SPD", 0.0, "m/s", 0.0, 50.0,
          "Discrete 1-cos gust: each set to a speed > 0 (even the value it has) starts a "
          "gust of that peak speed at once, shaped by SIM_WIND_G_DIR/_RISE/_HOLD and "
          "added to the wind; 0 starts none.", persist=False),
    Param("SIM_WIND_G_DIR", 0.0, "deg", 0.0, 360.0,
          "Direction the gust blows FROM, clockwise from north.", persist=False),
    Param("SIM_WIND_G_RISE", 1.0, "s", 0.05, 60.0,
          "Gust rise time: 1-cos up to the peak in this time (and down in as long).",
          persist=False),
    Param("SIM_WIND_G_HOLD", 0.0, "s", 0.0, 600.0,
          "Time the gust holds its peak between rise and fall.", persist=False),
    Param("seed", 0, "", 0, 2**31 - 1,
          "Turbulence seed (added to the vehicle seed and instance).", kind="int",
          section="wind"),
    Param("gusts", [], "", None, None,
          "Discrete 1-cos gusts (MIL-F-8785C): a list of [t_s, speed m/s, from_deg, rise_s, "
          "hold_s], each starting t_s of sim time after the start.", kind="list",
          section="wind"),
    Param("airspeed_min", 1.0, "m/s", 0.01, 50.0,
          "Lowest airspeed the Dryden field is swept past the vehicle at (hover).",
          section="wind"),
]
