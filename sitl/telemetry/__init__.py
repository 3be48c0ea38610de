"""Telemetry outputs beside MAVLink: the Zenoh bridge and the per-run flight logs
(MAVLink .tlog and ground-truth CSV). Nothing here feeds back into the vehicle."""
