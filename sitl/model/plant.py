"""The plant a config asks for: the full model or the simplified one (``physics.model``).
Above both model modules, so neither imports the other's choice."""
from __future__ import annotations

from sitl.model.airframe import Airframe
from sitl.model.physics import Quadrotor
from sitl.model.simplified import SimplifiedQuadrotor


def plant_from_config(cfg) -> Quadrotor:
    """Build from a `sitl.config.Config`: a `Quadrotor` (full model), or a
    `SimplifiedQuadrotor` when ``physics.model`` is ``simplified``, integrating with
    ``physics.integrator`` (rk4 | rk2). Raises ConfigError on
    inconsistent entries."""
    af = Airframe.from_config(cfg)
    cls = SimplifiedQuadrotor if af.simplified else Quadrotor
    return cls(af, integrator=cfg["physics.integrator"])
