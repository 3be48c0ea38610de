"""Parameter declarations of the control area (see sitl/params.py)."""
from sitl.params import Param

PARAMS: list[Param] = [
]
