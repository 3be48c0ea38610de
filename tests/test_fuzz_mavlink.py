"""Bad input against a hovering vehicle, in process (no sockets): random bytes, bad CRCs,
truncated frames, unknown ids, wrong targets, NaN/Inf in every float field of the messages
we handle. Nothing may raise, every command addressed to us gets exactly one ACK,
heartbeats keep their 1 Hz in sim time and the vehicle keeps hovering where it was."""
import math
import random

from pymavlink.dialects.v20 import common as mav

from sitl.api import Mode
from tests.mavlink_rig import Rig, acks, of_type

N_DATAGRAMS = 6000
PER_CHUNK = 6          # datagrams between two 4 ms physics chunks
BAD_FLOATS = (math.nan, math.inf, -math.inf)
# Commands whose numbers are required: NaN/Inf in every param must be DENIED.
NEEDS_NUMBERS = (400, 176, 178, 420, 511, 512, 510, 224, 193, 185)
INT_RANGES = {"b": (-128, 127), "B": (0, 255), "h": (-32768, 32767), "H": (0, 65535),
              "i": (-2**31, 2**31 - 1), "I": (0, 2**32 - 1), "q": (-2**63, 2**63 - 1),
              "Q": (0, 2**64 - 1)}


INT_TYPES = {"int8_t": "b", "uint8_t": "B", "int16_t": "h", "uint16_t": "H", "int32_t": "i",
             "uint32_t": "I", "int64_t": "q", "uint64_t": "Q"}


def _random_fields(cls, rng, bad_float: bool):
    """Values for every field of ``cls``: random ints, NaN/Inf (or random) floats."""
    vals = []
    for i, (name, ftype) in enumerate(zip(cls.fieldnames, cls.fieldtypes)):
        n = cls.lengths[cls.orders[i]]

        def one():
            if ftype in ("float", "double"):
                return rng.choice(BAD_FLOATS) if bad_float else rng.uniform(-1e6, 1e6)
            lo, hi = INT_RANGES[INT_TYPES[ftype]]
            return rng.randint(lo, hi)
        if ftype == "char":
            vals.append(bytes(rng.randrange(32, 127) for _ in range(rng.randrange(0, n + 1))))
        else:
            vals.append(one() if n == 1 else [one() for _ in range(n)])
    return cls(*vals)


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
    rng = random.Random(1234)
    handled = [mav.mavlink_map[i] for i in sorted(mav.mavlink_map)
               if mav.mavlink_map[i].msgname in rig.node.table]
    every = [mav.mavlink_map[i] for i in sorted(mav.mavlink_map)]
    good = rig.frame(mav.MAVLink_command_long_message(rig.sysid, 1, 31999, 0, 0, 0, 0, 0, 0, 0, 0))
    commands_to_us = 0
    rig.drain()
    t0 = rig.vehicle.t_us
    hb_times = []
    for k in range(N_DATAGRAMS):
        kind = k % 7
        if kind == 0:                                   # random bytes
            data = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 280)))
        elif kind == 1:                                 # bit flip (bad CRC / header)
            b = bytearray(good)
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
            data = bytes(b)
        elif kind == 2:                                 # truncated
            data = good[:rng.randrange(0, len(good) - 1)]
        elif kind == 3:                                 # unknown message id
            mid = rng.choice([300000, 0xFFFFFF, 999, 55555])
            payload = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 40)))
            data = bytes([0xFD, len(payload), 0, 0, 0, 255, 190, mid & 0xFF,
                          (mid >> 8) & 0xFF, mid >> 16]) + payload + b"\x00\x00"
        elif kind == 4:                                 # any message, wrong target
            m = _random_fields(rng.choice(every), rng, bad_float=False)
            for f in ("target_system", "target"):
                if hasattr(m, f):
                    setattr(m, f, rig.sysid + 1 + rng.randrange(100))
            data = rig.frame(m)
        elif kind == 5:                                 # handled messages, NaN/Inf floats
            cls = rng.choice(handled)
            m = _random_fields(cls, rng, bad_float=True)
            name = m.get_type()
            if name in ("MANUAL_CONTROL", "SET_MODE", "HEARTBEAT"):
                m.target = m.target_system = rig.sysid + 1  # their fields are ints: off target
            if hasattr(m, "target_system") and name not in ("SET_MODE",):
                m.target_system = rng.choice((0, rig.sysid))
            if hasattr(m, "target_component"):
                m.target_component = rng.choice((0, 1))
            if name in ("COMMAND_LONG", "COMMAND_INT"):
                m.command = rng.choice(NEEDS_NUMBERS + (192, 31999, 65000))
                if name == "COMMAND_INT":
                    m.frame = 6
                    m.x = m.y = 0  # random lat/lon ints would be a valid far-away goto
                commands_to_us += 1
            if name == "PARAM_SET":
                m.param_id = rng.choice([b"SIM_MOT1_LAMBDA", b"MIS_TAKEOFF_ALT", b"SYS_AUTOSTART",
                                         b"MPC_XY_VEL_MAX", b"BOGUS"])
            data = rig.frame(m)
        else:                                           # valid frame, v1, unknown command
            data = rig.frame(mav.MAVLink_command_long_message(
                rig.sysid, 1, 40000 + rng.randrange(1000), 0, *[rng.choice(BAD_FLOATS)] * 7),
                v1=rng.random() < 0.5)
            commands_to_us += 1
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
    assert n_acks == commands_to_us > N_DATAGRAMS // 7, (n_acks, commands_to_us)
    assert rig.node.bad_inputs > N_DATAGRAMS // 3     # garbage was seen and dropped
    print(f"fuzz: {N_DATAGRAMS} datagrams, {commands_to_us} commands, {rig.node.bad_inputs} "
          f"bad, {len(hb_times)} heartbeats in {elapsed_s:.1f} s sim")
    assert abs(len(hb_times) - elapsed_s) <= 1.0, (len(hb_times), elapsed_s)
    gaps = [b - a for a, b in zip(hb_times, hb_times[1:])]
    assert max(gaps) <= 1_010_000
    cm = rig.vehicle.commander
    assert cm.armed and cm.mode == Mode.HOLD
    pos = rig.vehicle.state.pos_ned
    assert math.dist(pos, pos0) < 1.0, (pos, pos0)
    assert all(lam == 1.0 for lam in rig.vehicle.state.lam)
