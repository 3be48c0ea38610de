"""Parameter declarations of the app area (see sitl/params.py)."""
from sitl.params import Param

PARAMS: list[Param] = [
]
