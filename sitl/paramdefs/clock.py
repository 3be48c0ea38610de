"""Parameter declarations of the process clock (sitl/clock.py, sitl/app.py)."""
from sitl.params import Param

PARAMS: list[Param] = [
    Param("SIM_SPEED", 1.0, "x", 0.0, 1e6,
          "Sim speed factor of the whole process, changed while running (sim time stays "
          "continuous, pacing restarts from now): 0 as fast as possible, else sim s per wall "
          "s. Starts at `sitl run --speed` (max: 0); not saved. With --lockstep also a cap.",
          persist=False),
]
