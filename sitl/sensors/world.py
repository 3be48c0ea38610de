"""What the world looks like to a sensor: static pressure with altitude (ISA) and the
NED -> FRD rotation of a world vector into the body (the Earth's field at home is
`sitl.sensors.models.earth_field_ned`)."""
from __future__ import annotations

from sitl.model.frames import quat_to_rotation

def rotate_ned_to_frd(q, v):
    """Vector v in NED -> FRD, with q = (w, x, y, z) the rotation FRD -> NED: R(q)^T v."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = quat_to_rotation(*q)
    a, b, c = v
    return (r00 * a + r10 * b + r20 * c, r01 * a + r11 * b + r21 * c,
            r02 * a + r12 * b + r22 * c)


def pressure_hpa(alt_amsl: float) -> float:
    """ISA static pressure [hPa] at altitude [m] AMSL (troposphere)."""
    return 1013.25 * (1.0 - 2.25577e-5 * alt_amsl) ** 5.25588
