"""Telemetry outputs beside MAVLink: the Zenoh bridge and the per-run flight logs
(MAVLink .tlog and ground-truth CSV; `logfile.LogFile` their common file handling). They
read the vehicle through `sitl.api.VehicleView` only; nothing here feeds back into it."""
