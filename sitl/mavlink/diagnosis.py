"""The motor diagnosis on MAVLink (issue 14): NAMED_VALUE_FLOAT, the standard message a GCS
plots as it comes (QGroundControl's Analyze / MAVLink Inspector, MAVProxy graph).

One stream row (`ROW`, in `sitl.mavlink.streams.TABLE`) at 80 Hz cycles through eight
names, so each is sent at 10 Hz:

    LAM1 .. LAM4        lam_hat_i, the estimated effectiveness of motor i [1] (1 healthy)
    LAM1_SD .. LAM4_SD  its 1-sigma uncertainty [1]

Motor i is the model's motor i = SIM_MOTi_LAMBDA = output channel i. ``time_boot_ms`` is
the vehicle's sim time; ``value`` is NaN while no estimator runs (FD_EST_EN 0). The
isolation decisions go out as STATUSTEXT ("motor 2 degraded: lambda 0.62"), from the
vehicle's "diagnosis" events.
"""
from __future__ import annotations

import math
import weakref

from pymavlink.dialects.v20 import common as mav

NAMES = tuple(f"LAM{i}" for i in (1, 2, 3, 4)) + tuple(f"LAM{i}_SD" for i in (1, 2, 3, 4))
RATE_HZ = 10.0 * len(NAMES)      # [Hz] the stream: every name at 10 Hz
_next: "weakref.WeakKeyDictionary[object, int]" = weakref.WeakKeyDictionary()


def named_value_float(n):
    """The next name of the cycle for node ``n`` (its own counter)."""
    k = _next.get(n, 0)
    _next[n] = (k + 1) % len(NAMES)
    d = n.vehicle.diagnosis
    if d is None:
        value = math.nan
    else:
        value = d.lam_hat[k] if k < 4 else d.sigma[k - 4]
    return mav.MAVLink_named_value_float_message((n.vehicle.t_us // 1000) & 0xFFFFFFFF,
                                                 NAMES[k].encode(), float(value))
