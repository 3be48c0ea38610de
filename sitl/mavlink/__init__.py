"""MAVLink face of the vehicle (PX4-flavoured): transport, codec, handlers, streams."""


def __getattr__(name):
    # Lazy: importing sitl.mavlink must not pull pymavlink into core-only users.
    if name == "MavlinkNode":
        from sitl.mavlink.node import MavlinkNode
        return MavlinkNode
    raise AttributeError(name)
