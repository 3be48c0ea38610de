"""Parameter declarations of the app area (see sitl/params.py): flight logs, Zenoh
telemetry rates and the placement of several vehicles. All rates are in sim time."""
from sitl.params import Param

PARAMS: list[Param] = [
    Param("csv_rate_hz", 125.0, "Hz", 1.0, 1000.0,
          "Ground-truth CSV sample rate (sim time). The period is rounded to a whole number "
          "of physics steps (at least one): 125 Hz is every 2nd 4 ms step at 250 Hz; "
          "100 Hz would also give 8 ms.", section="log"),
    Param("tlog", True, "", None, None,
          "Write the MAVLink telemetry log (.tlog) of every frame sent and received.",
          kind="bool", section="log"),
    Param("max_mb", 1000.0, "MB", 0.0, 1e7,
          "Cap of one run's logs (all files together); when reached every log stops with "
          "one line, the vehicle flies on. 0 = no cap. --log-max-mb overrides it.",
          section="log"),
    Param("pose_rate_hz", 50.0, "Hz", 0.1, 1000.0,
          "Zenoh sitl/<sysid>/pose publication rate (sim time).", section="zenoh"),
    Param("motors_rate_hz", 50.0, "Hz", 0.1, 1000.0,
          "Zenoh sitl/<sysid>/motors publication rate (sim time).", section="zenoh"),
    Param("status_rate_hz", 1.0, "Hz", 0.1, 100.0,
          "Zenoh sitl/<sysid>/status periodic rate (sim time); also sent on every change.",
          section="zenoh"),
    Param("spacing", 3.0, "m", 0.5, 100.0,
          "Distance between neighbouring vehicles of one --count run (rows of 10 along east).",
          section="fleet"),
]
