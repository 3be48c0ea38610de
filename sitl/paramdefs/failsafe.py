"""Parameter declarations of the failsafe area (see sitl/params.py)."""
from sitl.params import Param

PARAMS: list[Param] = [
]
