"""A socket-free rig for the MAVLink protocol tests: a real Vehicle and a real MavlinkNode
whose links write into lists instead of sockets; a client encodes messages as a GCS
(sysid 255 / compid 190, like QGC) and feeds the bytes to a link as if they came from a
UDP peer. Bytes in, bytes out. With ``strict=True`` the node sees the vehicle only through
`StrictView`: any use of something outside `sitl.api.VehicleView` raises."""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mav

from sitl.api import VehicleView
from sitl.config import load_config
from sitl.mavlink.codec import Decoder
from sitl.mavlink.node import MavlinkNode

CLIENT_ADDR = ("127.0.0.1", 40000)

#: The names `VehicleView` declares (methods and read-only properties).
VIEW_MEMBERS = frozenset(n for n in vars(VehicleView) if not n.startswith("_"))


class StrictView:
    """A vehicle seen through `VehicleView` only: other attributes raise AttributeError."""

    def __init__(self, vehicle):
        object.__setattr__(self, "_vehicle", vehicle)

    def __getattr__(self, name):
        if name not in VIEW_MEMBERS:
            raise AttributeError(f"{name!r} is not part of sitl.api.VehicleView")
        return getattr(self._vehicle, name)

    def __setattr__(self, name, value):
        raise AttributeError(f"VehicleView is read-only (tried to set {name!r})")


class Rig:
    def __init__(self, instance: int = 1, overrides: dict | None = None,
                 client_sysid: int = 255, client_compid: int = 190, strict: bool = False):
        from sitl.vehicle import Vehicle
        self.cfg = load_config(overrides=overrides)
        self.vehicle = Vehicle(self.cfg, instance=instance)
        self.node = MavlinkNode(StrictView(self.vehicle) if strict else self.vehicle, self.cfg,
                                instance)
        self.sysid = self.vehicle.sysid
        self.sent: dict[str, list[tuple[bytes, tuple]]] = {}
        for link in self.node.links:
            self.sent[link.name] = []
            link.sink = (lambda name: lambda d, a: self.sent[name].append((d, a)))(link.name)
        self.node.started = True  # links are "open" (sinks), without sockets
        self.tx = mav.MAVLink(None, srcSystem=client_sysid, srcComponent=client_compid)
        self.dec = Decoder()
        self.link = self.node.links[-1]      # the API link by default
        # a client introduces itself with a heartbeat (first contact is answered at once)
        self.feed(self.frame(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)))
        self.drain()

    # --- client side
    def frame(self, msg, v1: bool = False) -> bytes:
        b = msg.pack(self.tx, force_mavlink1=v1)
        self.tx.seq = (self.tx.seq + 1) & 0xFF
        return bytes(b)

    def feed(self, data: bytes, addr=CLIENT_ADDR, link=None) -> None:
        (link or self.link)._received(data, addr)

    def send(self, msg, addr=CLIENT_ADDR, link=None, v1: bool = False) -> list:
        """Send one message; return the decoded messages sent back to ``addr``."""
        self.drain()
        self.feed(self.frame(msg, v1), addr, link)
        return self.replies(addr)

    def replies(self, addr=CLIENT_ADDR) -> list:
        out = []
        for name in self.sent:
            for d, a in self.sent[name]:
                if a == addr:
                    out += self.dec.parse(d)
        return out

    def all_sent(self, link_name: str | None = None) -> list:
        out = []
        for name, lst in self.sent.items():
            if link_name is None or name == link_name:
                for d, _a in lst:
                    out += self.dec.parse(d)
        return out

    def drain(self) -> None:
        for lst in self.sent.values():
            lst.clear()

    # --- vehicle side
    def run(self, seconds: float, poll_every_s: float = 0.004) -> None:
        """Advance sim time, polling the node after each chunk (as the app does)."""
        v = self.vehicle
        end = v.t_us + int(seconds * 1e6)
        step = int(poll_every_s * 1e6)
        while v.t_us < end:
            v.run_until(min(end, v.t_us + step))
            self.node.poll()

    def cmd(self, command: int, *params: float, target=None, addr=CLIENT_ADDR) -> list:
        p = list(params) + [0.0] * (7 - len(params))
        ts = self.sysid if target is None else target
        return self.send(mav.MAVLink_command_long_message(ts, 1, command, 0, *p), addr)

    def cmd_int(self, command: int, frame: int, p1=0.0, p2=0.0, p3=0.0, p4=0.0, x=0, y=0,
                z=0.0) -> list:
        return self.send(mav.MAVLink_command_int_message(
            self.sysid, 1, frame, command, 0, 0, p1, p2, p3, p4, x, y, z))


def of_type(msgs, name: str, compid: int | None = 1) -> list:
    """The messages of type ``name`` from component ``compid`` (1: the autopilot; the
    camera is 100; None: any)."""
    return [m for m in msgs if m.get_type() == name and
            (compid is None or m.get_srcComponent() == compid)]


def acks(msgs) -> list:
    return of_type(msgs, "COMMAND_ACK")


def texts(msgs) -> list[str]:
    """STATUSTEXT texts, MAVLink 2 chunks (same id) joined."""
    out: list[str] = []
    chunks: dict[int, list[str]] = {}
    for m in of_type(msgs, "STATUSTEXT"):
        if m.id == 0:
            out.append(m.text)
        else:
            chunks.setdefault(m.id, []).append(m.text)
    return out + ["".join(c) for c in chunks.values()]
