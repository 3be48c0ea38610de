"""Bad-input generator shared by the fuzz tests: random bytes, bit flips (bad CRC), truncated
frames, unknown message ids, any message with a wrong target, and the messages the vehicle
handles addressed to it with NaN/Inf in every float field. Nothing here is a valid request
that would change a hovering vehicle's flight (e.g. no valid goto, mode or land command).
"""
from __future__ import annotations

import math
import random

from pymavlink.dialects.v20 import common as mav

BAD_FLOATS = (math.nan, math.inf, -math.inf)
# Commands whose numbers are required: NaN/Inf in every param must be DENIED.
NEEDS_NUMBERS = (400, 176, 178, 420, 511, 512, 510, 224, 193, 185)
INT_RANGES = {"int8_t": (-128, 127), "uint8_t": (0, 255), "int16_t": (-32768, 32767),
              "uint16_t": (0, 65535), "int32_t": (-2**31, 2**31 - 1), "uint32_t": (0, 2**32 - 1),
              "int64_t": (-2**63, 2**63 - 1), "uint64_t": (0, 2**64 - 1)}


def random_message(cls, rng: random.Random, bad_float: bool):
    """An instance of ``cls`` with random ints and NaN/Inf (or random) floats."""
    vals = []
    for i, ftype in enumerate(cls.fieldtypes):
        n = cls.lengths[cls.orders[i]]

        def one():
            if ftype in ("float", "double"):
                return rng.choice(BAD_FLOATS) if bad_float else rng.uniform(-1e6, 1e6)
            lo, hi = INT_RANGES[ftype]
            return rng.randint(lo, hi)
        if ftype == "char":
            vals.append(bytes(rng.randrange(32, 127) for _ in range(rng.randrange(0, n + 1))))
        else:
            vals.append(one() if n == 1 else [one() for _ in range(n)])
    return cls(*vals)


class Fuzzer:
    """Datagrams for a vehicle of ``sysid`` that handles the message types ``handled``.
    ``commands_to_us`` counts the commands that must each get exactly one ACK."""

    def __init__(self, sysid: int, handled: set[str], seed: int = 1234):
        self.sysid = sysid
        self.rng = random.Random(seed)
        self.tx = mav.MAVLink(None, srcSystem=255, srcComponent=190)
        self.handled = [mav.mavlink_map[i] for i in sorted(mav.mavlink_map)
                        if mav.mavlink_map[i].msgname in handled]
        self.every = [mav.mavlink_map[i] for i in sorted(mav.mavlink_map)]
        self.good = self.frame(mav.MAVLink_command_long_message(
            sysid, 1, 31999, 0, 0, 0, 0, 0, 0, 0, 0))
        self.commands_to_us = 0

    def frame(self, msg, v1: bool = False) -> bytes:
        b = bytes(msg.pack(self.tx, force_mavlink1=v1))
        self.tx.seq = (self.tx.seq + 1) & 0xFF
        return b

    def datagram(self, k: int) -> bytes:
        rng = self.rng
        kind = k % 7
        if kind == 0:                                   # random bytes
            return bytes(rng.randrange(256) for _ in range(rng.randrange(0, 280)))
        if kind == 1:                                   # bit flip (bad CRC / header)
            b = bytearray(self.good)
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
            return bytes(b)
        if kind == 2:                                   # truncated
            return self.good[:rng.randrange(0, len(self.good) - 1)]
        if kind == 3:                                   # unknown message id
            mid = rng.choice([300000, 0xFFFFFF, 999, 55555])
            payload = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 40)))
            return bytes([0xFD, len(payload), 0, 0, 0, 255, 190, mid & 0xFF,
                          (mid >> 8) & 0xFF, mid >> 16]) + payload + b"\x00\x00"
        if kind == 4:                                   # any message, wrong target
            m = random_message(rng.choice(self.every), rng, bad_float=False)
            for f in ("target_system", "target"):
                if hasattr(m, f):
                    setattr(m, f, self.sysid + 1 + rng.randrange(100))
            return self.frame(m)
        if kind == 5:                                   # handled messages, NaN/Inf floats
            m = random_message(rng.choice(self.handled), rng, bad_float=True)
            name = m.get_type()
            if name in ("MANUAL_CONTROL", "SET_MODE"):
                m.target = m.target_system = self.sysid + 1  # all-int fields: keep off target
            elif hasattr(m, "target_system"):
                m.target_system = rng.choice((0, self.sysid))
            if hasattr(m, "target_component"):
                m.target_component = rng.choice((0, 1))
            if name in ("COMMAND_LONG", "COMMAND_INT"):
                m.command = rng.choice(NEEDS_NUMBERS + (192, 31999, 65000))
                if name == "COMMAND_INT":
                    m.frame = 6
                    m.x = m.y = 0  # random lat/lon ints would be a valid far-away goto
                self.commands_to_us += 1
            if name == "PARAM_SET":
                m.param_id = rng.choice([b"SIM_MOT1_LAMBDA", b"MIS_TAKEOFF_ALT",
                                         b"SYS_AUTOSTART", b"MPC_XY_VEL_MAX", b"BOGUS"])
            return self.frame(m)
        self.commands_to_us += 1                         # valid frame (v1/v2), unknown command
        return self.frame(mav.MAVLink_command_long_message(
            self.sysid, 1, 40000 + rng.randrange(1000), 0, *[rng.choice(BAD_FLOATS)] * 7),
            v1=rng.random() < 0.5)
