"""Streams framed from constructor arguments (no message object) send the same bytes as
the message objects the same builders make on request, noise included."""
from sitl.config import load_config
from sitl.mavlink.node import MavlinkNode
from sitl.mavlink.streams import TABLE
from sitl.vehicle import Vehicle


def test_fast_streams_send_what_the_message_objects_send():
    cfg = load_config(overrides={"sensors": {"noise_on_state": True}})
    # the sensors are the vehicle's: three vehicles, same seeds, same flight, same noise
    vs = [Vehicle(cfg, instance=37, seed=4) for _ in range(3)]
    a, b, c = (MavlinkNode(v, cfg, 37) for v in vs)
    fast = [d for d in TABLE if d.args is not None]
    assert {d.name for d in fast} >= {"ATTITUDE", "GLOBAL_POSITION_INT", "HIGHRES_IMU"}
    for v in vs:
        v.run_until(100_000)
        v.commander.arm()
        v.commander.takeoff(5.0)
    for t_end in (150_000, 2_000_000, 4_000_000):
        for v in vs:
            v.run_until(t_end)
        for d in fast:
            b.enc.mav.seq = a.enc.mav.seq
            assert a.encode_args(d.cls, d.args(a)) == b.encode(d.build(b)), d.name
            assert d.build(c).get_type() == d.name
