"""The MAVLink client library: one ground-station side used by `sitl test` (scenarios), the
tests and the tools. `Link` receives (one pump, the vehicle's state as heard, waits in sim
time); `VehicleClient` adds commands, modes, arming, parameters and mission uploads.
Imports only sitl.api, sitl.paramdefs (the port plan), sitl.model.frames and pymavlink.
"""
from sitl.client.link import (GCS_COMPID, GCS_SYSID, Link, LinkError, WaitTimeout,  # noqa: F401
                              api_port, decode_param, encode_param, mavlink, mode_name,
                              vehicle_ports)
from sitl.client.vehicle import VehicleClient, result_name  # noqa: F401
