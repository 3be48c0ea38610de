"""Parameter declarations of the fault console (`sitl run --web`, sitl/web): config-only
entries of the ``web`` section."""
from sitl.params import Param

PARAMS: list[Param] = [
    Param("enabled", False, "", None, None,
          "Serve the fault console in the browser, as `sitl run --web` does (needs the "
          "`web` extra: aiohttp).", kind="bool", section="web"),
    Param("port", 0, "", 0, 65535,
          "TCP port of the console on 127.0.0.1; 0 = 8080 + instance.", kind="int",
          section="web"),
    Param("rate_hz", 30.0, "Hz", 1.0, 30.0,
          "State frames per browser tab (wall clock, whatever --speed).", section="web"),
]
