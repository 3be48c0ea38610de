"""The commander: arming, PX4 flight modes and the flight task each runs.

- `commander`: the `Commander` (arming, mode switching, home, inputs, the active task).
- `modes`: the mode table (guards and task factories as callables), pre-arm checks.
- `landing`: `GroundState` (landed, land detector, auto-disarm).
- `missions`: the commander's mission requests (upload, clear, set current, start).
"""
from sitl.commander.commander import Commander

__all__ = ["Commander"]
