"""Bad input against a hovering vehicle, in process (no sockets): random bytes, bad CRCs,
truncated frames, unknown ids, wrong targets, NaN/Inf in every float field of the messages
we handle. Nothing may raise, every command addressed to us gets exactly one ACK,
heartbeats keep their 1 Hz in sim time and the vehicle keeps hovering where it was."""
import math

from sitl.api import Mode
from tests.mavlink_fuzz import Fuzzer
from tests.mavlink_rig import Rig, acks, of_type

N_DATAGRAMS = 6000
PER_CHUNK = 6          # datagrams between two 4 ms physics chunks


def _hover(rig):
    rig.run(1.0)
    cm = rig.vehicle.commander
    assert cm.takeoff(None).ok
    assert cm.arm().ok
    for _ in range(40):
        rig.run(0.5)
        if cm.mode == Mode.HOLD and abs(rig.vehicle.state.v_ned[2]) < 0.05 \
                and -rig.vehicle.state.pos_ned[2] > 1.0:
            break
    rig.run(2.0)
    assert cm.armed and cm.mode == Mode.HOLD
    return rig.vehicle.state.pos_ned


def test_fuzz_hovering_vehicle_keeps_flying():
    rig = Rig(instance=3)
    pos0 = _hover(rig)
    fz = Fuzzer(rig.sysid, set(rig.node.table))
    rig.drain()
    t0 = rig.vehicle.t_us
    hb_times = []
    for k in range(N_DATAGRAMS):
        data = fz.datagram(k)
        rig.feed(data)
        if k % PER_CHUNK == PER_CHUNK - 1:
            rig.run(0.004)
            for m in of_type(rig.all_sent("gcs"), "HEARTBEAT"):
                hb_times.append(rig.vehicle.t_us)
            for lst in (rig.sent["gcs"],):
                lst.clear()
    elapsed_s = (rig.vehicle.t_us - t0) / 1e6
    assert rig.node._errors == {}, rig.node._errors
    assert all(link.errors == 0 for link in rig.node.links)
    n_acks = len(acks(rig.replies()))
    assert n_acks == fz.commands_to_us > N_DATAGRAMS // 7, (n_acks, fz.commands_to_us)
    assert rig.node.bad_inputs > N_DATAGRAMS // 3     # garbage was seen and dropped
    print(f"fuzz: {N_DATAGRAMS} datagrams, {fz.commands_to_us} commands, {rig.node.bad_inputs} "
          f"bad, {len(hb_times)} heartbeats in {elapsed_s:.1f} s sim")
    assert abs(len(hb_times) - elapsed_s) <= 1.0, (len(hb_times), elapsed_s)
    gaps = [b - a for a, b in zip(hb_times, hb_times[1:])]
    assert max(gaps) <= 1_010_000
    cm = rig.vehicle.commander
    assert cm.armed and cm.mode == Mode.HOLD
    pos = rig.vehicle.state.pos_ned
    assert math.dist(pos, pos0) < 1.0, (pos, pos0)
    assert all(lam == 1.0 for lam in rig.vehicle.state.lam)
