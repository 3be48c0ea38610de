"""Parameter declarations of the flight logs (ULog, see sitl/telemetry/ulog_logger.py):
PX4's SDLOG_* names and meanings."""
from sitl.params import Param

PARAMS: list[Param] = [
    Param("SDLOG_MODE", 0, "", -1, 2,
          "When ULogs are written (read at start and at each arming): -1 never, 0 from "
          "arming to disarm (PX4's default), 1 from boot until the first disarm, 2 from "
          "boot until the emulator stops.", kind="int", choices=(-1, 0, 1, 2)),
]
