"""The motor diagnosis on MAVLink (issue 14): NAMED_VALUE_FLOAT, the standard message a GCS
plots as it comes (QGroundControl's Analyze / MAVLink Inspector, MAVProxy graph).

One stream row (`ROW`, in `sitl.mavlink.streams.TABLE`) at 10 Hz sends eight messages at
each of its instants, one per name (its rate is every name's rate):

    LAM1 .. LAM4        lam_hat_i, the estimated effectiveness of motor i [1] (1 healthy)
    LAM1_SD .. LAM4_SD  its 1-sigma uncertainty [1]

Motor i is the model's motor i = SIM_MOTi_LAMBDA = output channel i. ``time_boot_ms`` is
the vehicle's sim time; ``value`` is NaN while no estimator runs (FD_EST_EN 0). The
isolation decisions go out as STATUSTEXT ("motor 2 degraded: lambda 0.62"), from the
vehicle's "diagnosis" events.
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mav

NAMES = tuple(f"LAM{i}" for i in (1, 2, 3, 4)) + tuple(f"LAM{i}_SD" for i in (1, 2, 3, 4))
RATE_HZ = 10.0      # [Hz] the stream, and so each name
_NAMES_B = tuple(n.encode() for n in NAMES)
_NAN8 = (math.nan,) * 8


def named_value_float_args(n) -> list[tuple]:
    """The constructor arguments of the eight messages (names in `NAMES` order) of node
    ``n`` now: lam_hat then sigma of `VehicleView.diagnosis`, NaN while none runs."""
    v = n.vehicle
    d = v.diagnosis
    values = _NAN8 if d is None else d.lam_hat + d.sigma
    t_ms = (v.t_us // 1000) & 0xFFFFFFFF
    return [(t_ms, name, float(x)) for name, x in zip(_NAMES_B, values)]


def named_value_float(n):
    """One message (LAM1), for a request of the message by id."""
    return mav.MAVLink_named_value_float_message(*named_value_float_args(n)[0])
