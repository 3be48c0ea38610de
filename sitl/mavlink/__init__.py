"""MAVLink face of the vehicle, PX4-flavoured (the contract: shared/MAVLINK.md). The node
reads and drives the vehicle through `sitl.api.VehicleView` only; the sensor models are the
vehicle's (sitl/sensors), the builders only encode their samples.

Layout (transport, codec and handlers stay apart; handlers and streams are tables):
    transport.py     asyncio UDP links, bounded peer tables, ICMP tolerance (bytes only)
    links.py         the link table from the config (PX4-SITL defaults + mavlink.links)
    codec.py         pymavlink encode-once / parse-per-datagram, PX4 bytewise param floats
    handlers.py      message type -> handler (link-level, sticks, setpoints, dispatch)
    commands.py      MAV_CMD id -> handler (exactly one COMMAND_ACK each)
    params_proto.py  PARAM_* over the one declaration table
    mission_proto.py mission upload / download / clear / current
    offboard.py      setpoint messages -> OffboardSetpoint, MANUAL_CONTROL -> sticks
    streams.py       message -> (builder, default rate), per-link sim-time scheduler
    telemetry.py     the builders (vehicle state and sensor samples -> messages)
    signing.py       MAVLink 2 signing policy
    node.py          MavlinkNode: wires all of the above for one vehicle

Numbering: motor i = SIM_MOTi_LAMBDA = SERVO_OUTPUT_RAW servo{i}_raw =
ACTUATOR_OUTPUT_STATUS actuator[i-1] = MAV_CMD_INJECT_FAILURE instance i (0 = all).
"""

