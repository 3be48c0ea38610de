"""Parameter declarations of the mavlink area (see sitl/params.py)."""
from sitl.params import Param

PARAMS: list[Param] = [
]
