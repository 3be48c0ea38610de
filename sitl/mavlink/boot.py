"""What a vehicle sends while it boots, before its node exists: one SYS_STATUS (nothing
present or healthy yet) and one HEARTBEAT with MAV_STATE_UNINIT (0), disarmed, in the mode
it starts in.

The app binds every MAVLink port first, sends these two frames from each socket to the
link's fixed remote (the GCS and API ports), then builds the vehicle and its node. A GCS
sees the vehicle as soon as the process can answer for it. PX4 does the same: its mavlink
module sends HEARTBEATs whether or not its commander has published a vehicle status yet,
and until then reports MAV_STATE_UNINIT (arming state INIT). What a client sends
meanwhile waits in the bound socket and is answered once the node runs. SYS_STATUS goes
first, as the node's first frames do (MAVSDK's health reads it).
"""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mav

from sitl.api import BOOT_MODE
from sitl.mavlink.codec import Encoder
from sitl.mavlink.links import link_specs

COMPID = 1                  # MAV_COMP_ID_AUTOPILOT1 (as sitl.mavlink.node)


def boot_frames(enc: Encoder, mav_type: int) -> list[bytes]:
    """SYS_STATUS (no sensor present, enabled or healthy; battery unknown) and HEARTBEAT
    (PX4, MAV_STATE_UNINIT, disarmed in the mode the commander starts in), framed by
    ``enc``."""
    return [enc.encode(mav.MAVLink_sys_status_message(0, 0, 0, 0, 65535, -1, -1,
                                                      0, 0, 0, 0, 0, 0)),
            enc.encode(mav.MAVLink_heartbeat_message(
                mav_type, mav.MAV_AUTOPILOT_PX4, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                BOOT_MODE.value, mav.MAV_STATE_UNINIT, 3))]


def announce(sockets: list, cfg, instance: int) -> int:
    """Send the boot frames of vehicle ``instance`` (sysid 1 + instance; ``cfg`` its config
    with any saved parameters) from each of its bound ``sockets`` (`bind_links` order) to
    the link's fixed remote; links without one have nobody to tell yet. Returns the next
    sequence number, which the node's encoder continues from (a GCS counts a repeated
    sequence number as lost frames)."""
    enc = Encoder(1 + instance, COMPID)
    frames = boot_frames(enc, int(cfg.params["MAV_TYPE"]))
    for sock, spec in zip(sockets, link_specs(cfg, instance)):
        if spec.remote is None:
            continue
        for frame in frames:
            try:
                sock.sendto(frame, spec.remote)
            except OSError:   # nobody there, or a full buffer: the node's frames follow
                break
    return enc.mav.seq
