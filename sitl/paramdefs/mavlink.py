"""Parameter declarations of the mavlink area (see sitl/params.py).

MAVLink parameters (served over the param protocol, PX4 names): SYS_*, MAV_*, BAT1_*.
Config-only sections:
- ``mavlink:``  links (default PX4-SITL links, extra links, per-link stream rates), peers.
"""
from sitl.params import Param

PARAMS: list[Param] = [
    # --- MAVLink parameters -----------------------------------------------------------
    Param("SYS_FAILURE_EN", 1, "", 0, 1,
          "Enable MAV_CMD_INJECT_FAILURE (1, default here so MAVSDK's Failure plugin works; "
          "PX4 defaults to 0).", kind="int", choices=(0, 1)),
    Param("SYS_AUTOSTART", 4001, "", 0, 9999999,
          "Airframe id, as PX4 reports it (4001 = generic quadrotor x).", kind="int"),
    Param("SYS_HITL", 0, "", 0, 2, "HITL mode (always 0: this is SITL).", kind="int"),
    Param("MAV_SYS_ID", 1, "", 1, 250,
          "MAVLink system id; the vehicle of instance i uses 1 + i (read-only at runtime).",
          kind="int", persist=False),
    Param("MAV_COMP_ID", 1, "", 1, 250, "MAVLink component id of the autopilot.", kind="int"),
    Param("MAV_TYPE", 2, "", 0, 50, "MAV_TYPE reported in HEARTBEAT (2 = quadrotor).",
          kind="int"),
    Param("MAV_PROTO_VER", 2, "", 1, 2, "MAVLink protocol version sent (2).", kind="int"),
    Param("BAT1_N_CELLS", 4, "", 1, 16, "Number of battery cells in series.", kind="int"),
    Param("BAT1_CAPACITY", 5000.0, "mAh", 1.0, 100000.0, "Battery capacity."),
    Param("BAT1_V_CHARGED", 4.2, "V", 3.0, 5.0, "Cell voltage when full."),
    Param("BAT1_V_EMPTY", 3.5, "V", 2.5, 4.5, "Cell voltage when empty."),
    Param("BAT1_I_HOVER", 8.0, "A", 0.0, 500.0,
          "Battery current at hover thrust (scaled with total commanded thrust)."),

    # --- mavlink: links and streams -------------------------------------------------
    Param("gcs", True, "", None, None,
          "Open the default GCS link: local UDP gcs_local_base + i -> host:gcs_remote_port.",
          kind="bool", section="mavlink"),
    Param("api", True, "", None, None,
          "Open the default API link: local UDP api_local_base + i -> host:api_remote_base + i.",
          kind="bool", section="mavlink"),
    Param("host", "127.0.0.1", "", None, None,
          "Host the default links send to and bind on.", kind="str", section="mavlink"),
    Param("gcs_local_base", 18570, "", 1024, 65000, "Local port base of the GCS link.",
          kind="int", section="mavlink"),
    Param("gcs_remote_port", 14550, "", 1, 65535,
          "Remote port of the GCS link (the same for every instance).",
          kind="int", section="mavlink"),
    Param("api_local_base", 14580, "", 1024, 65000, "Local port base of the API link.",
          kind="int", section="mavlink"),
    Param("api_remote_base", 14540, "", 1, 65000, "Remote port base of the API link.",
          kind="int", section="mavlink"),
    Param("links", [], "", None, None,
          "Extra links / overrides: list of {name, mode: out|listen, host, port, local_port, "
          "rates: {MESSAGE: Hz}}; name gcs or api overrides the rates of a default link.",
          kind="list", section="mavlink"),
    Param("allow_remote", False, "", None, None,
          "Accept datagrams from non-loopback addresses (off: only 127.0.0.0/8 and ::1).",
          kind="bool", section="mavlink"),
    Param("max_peers", 8, "", 1, 64,
          "Peers remembered per link (the least recently heard is forgotten first).",
          kind="int", section="mavlink"),
    Param("peer_timeout", 10.0, "s", 0.5, 3600.0,
          "A learned peer silent this long (wall time) is forgotten.", section="mavlink"),
    Param("rate_scale", 1.0, "1", 0.0, 10.0,
          "Multiplies every default stream rate (0 stops all streams but HEARTBEAT).",
          section="mavlink"),
]
