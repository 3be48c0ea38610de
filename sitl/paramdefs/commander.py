"""Parameter declarations of the commander area (see sitl/params.py)."""
from sitl.params import Param

PARAMS: list[Param] = [
]
