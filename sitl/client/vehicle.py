"""What a ground station asks of a PX4 vehicle over the `Link`: commands with ACK (and
retry), modes (`sitl.api.Mode`), arming, parameters, mission uploads, message rates, and
the vehicle's geodesy (`sitl.model.frames.Home`, WGS-84) for waypoints. All waits count
the vehicle's sim time; a reply's window also lasts `REPLY_MIN_WALL_S` of wall time.
"""
from __future__ import annotations

import math
import time

from sitl.api import FORCE_ARM_MAGIC, Mode
from sitl.client.link import (REPLY_MIN_WALL_S, Link, LinkError, WaitTimeout, encode_param,
                              mavlink)
from sitl.model.frames import Home

IN_PROGRESS = mavlink.MAV_RESULT_IN_PROGRESS


def result_name(result: int) -> str:
    """MAV_RESULT value -> its name without the prefix (ACCEPTED, DENIED, ...)."""
    e = mavlink.enums["MAV_RESULT"].get(result)
    return e.name.removeprefix("MAV_RESULT_") if e is not None else str(result)


class VehicleClient(Link):
    """A pymavlink ground station for one vehicle (see `Link` for the received state)."""

    # ---- connection -------------------------------------------------------------------
    def connect(self, timeout_real: float = 30.0, home: bool = True) -> None:
        """Wait for the vehicle's HEARTBEAT, LOCAL_POSITION_NED and GLOBAL_POSITION_INT
        (wall time: there is no sim time before them), then, with ``home``, request
        HOME_POSITION (it also streams at 0.5 Hz: whichever comes first)."""
        try:
            self.wait(lambda: self.heartbeats and self.lat is not None
                      and "LOCAL_POSITION_NED" in self.last, None, "the first telemetry",
                      wall_s=timeout_real, stall_s=timeout_real + 1.0)
        except WaitTimeout:
            raise LinkError(f"no HEARTBEAT/GLOBAL_POSITION_INT from sysid {self.sysid} "
                            f"within {timeout_real:.0f} s") from None
        except LinkError as e:
            raise LinkError(f"{e} before its first HEARTBEAT") from None
        if home:
            self.send_command(mavlink.MAV_CMD_REQUEST_MESSAGE,
                              mavlink.MAVLINK_MSG_ID_HOME_POSITION)
            try:
                self.wait(lambda: self.home is not None, 10.0, "HOME_POSITION",
                          min_wall_s=REPLY_MIN_WALL_S)
            except WaitTimeout:
                raise LinkError("no HOME_POSITION from the vehicle") from None

    def set_rates(self, hz: float, wanted=(), unwanted=()) -> None:
        """SET_MESSAGE_INTERVAL: the messages ``wanted`` at ``hz``, the ``unwanted`` ones
        stopped (interval -1), pipelined: one round trip in all."""
        cmd = mavlink.MAV_CMD_SET_MESSAGE_INTERVAL
        n0, sent = len(self.acks), 0
        for name in (*wanted, *unwanted):
            mid = getattr(mavlink, f"MAVLINK_MSG_ID_{name}", None)
            if mid is not None:
                self.send_command(cmd, mid, 1e6 / hz if name in wanted else -1)
                sent += 1
        try:
            self.wait(lambda: sum(c == cmd for c, _ in self.acks[n0:]) >= sent, 5.0,
                      "the message interval ACKs", wall_s=1.0)
        except WaitTimeout:
            pass  # the streams come anyway; rates are an optimisation

    # ---- commands ---------------------------------------------------------------------
    def send_command(self, cmd: int, *p: float, frame: int | None = None, x: int = 0,
                     y: int = 0, z: float = 0.0, confirmation: int = 0) -> None:
        """COMMAND_LONG (p1..p7), or COMMAND_INT in ``frame`` (p1..p4, x, y, z); no wait."""
        p = list(p) + [0.0] * (7 - len(p))
        if frame is None:
            self.conn.mav.command_long_send(self.sysid, 1, cmd, confirmation, *p)
        else:
            self.conn.mav.command_int_send(self.sysid, 1, frame, cmd, 0, 0, *p[:4], x, y, z)

    def command(self, cmd: int, *p: float, frame: int | None = None, x: int = 0, y: int = 0,
                z: float = 0.0, check: bool = True, retries: int = 0,
                sim_s: float = 3.0) -> int:
        """Send and wait ``sim_s`` [s sim] for its final COMMAND_ACK (IN_PROGRESS ones are
        skipped), resending up to ``retries`` times; returns the MAV_RESULT. ``check``:
        raise LinkError unless ACCEPTED (with the STATUSTEXTs that explain it)."""
        n_texts = len(self.texts)
        for attempt in range(retries + 1):
            n0 = len(self.acks)
            self.send_command(cmd, *p, frame=frame, x=x, y=y, z=z,
                              confirmation=min(attempt, 255))

            def final():
                return next((r for c, r in self.acks[n0:] if c == cmd and r != IN_PROGRESS),
                            None)
            try:
                res = self.wait(lambda: final() is not None, sim_s, f"ACK of {cmd}",
                                wall_s=max(10.0, 2 * sim_s), min_wall_s=REPLY_MIN_WALL_S)
            except WaitTimeout:
                continue
            res = final()
            if check and res != mavlink.MAV_RESULT_ACCEPTED:
                raise LinkError(f"command {cmd} refused: {result_name(res)}"
                                f"{self.texts_since(n_texts)}")
            return res
        raise WaitTimeout(f"no COMMAND_ACK for command {cmd} after {retries + 1} tries; "
                          f"last texts: {[x[2] for x in self.texts[-5:]]}")

    def texts_since(self, n: int, sim_s: float = 0.2) -> str:
        """The STATUSTEXTs after index ``n`` (the vehicle explains a refusal there, just
        after the ACK: wait up to ``sim_s`` [s sim] for one), as " (a; b)"."""
        try:
            self.wait(lambda: len(self.texts) > n, sim_s, "a STATUSTEXT", wall_s=0.2)
        except WaitTimeout:
            pass
        texts = [t for _, _, t in self.texts[n:]]
        return f" ({'; '.join(texts)})" if texts else ""

    def set_mode(self, name: str, wait: bool = True, **kw) -> None:
        """DO_SET_MODE to the PX4 mode ``name`` (`sitl.api.Mode`); with ``wait``, until the
        HEARTBEAT shows it."""
        m = Mode[name]
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (
            mavlink.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        self.command(mavlink.MAV_CMD_DO_SET_MODE, base, m.main, m.sub, **kw)
        if wait:
            try:
                self.wait(lambda: self.mode == name, 5.0, f"mode {name}", wall_s=10.0)
            except WaitTimeout:
                raise LinkError(f"mode {name} accepted but HEARTBEAT still shows "
                                f"{self.mode}") from None

    def arm(self, force: bool = False, **kw) -> None:
        self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, FORCE_ARM_MAGIC if force else 0,
                     **kw)
        self.wait(lambda: self.armed, 5.0, "armed")

    def disarm(self, force: bool = False, **kw) -> None:
        self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE_ARM_MAGIC if force else 0,
                     **kw)

    # ---- parameters -------------------------------------------------------------------
    def get_param(self, name: str, retries: int = 2, sim_s: float = 5.0) -> float | int:
        """PARAM_REQUEST_READ until its PARAM_VALUE; the value (ints decoded from PX4's
        bytewise encoding; its type in ``param_types``)."""
        for _ in range(retries + 1):
            self.params.pop(name, None)
            self.conn.mav.param_request_read_send(self.sysid, 1, name.encode(), -1)
            try:
                self.wait(lambda: name in self.params, sim_s, f"PARAM_VALUE {name}",
                          min_wall_s=REPLY_MIN_WALL_S)
                return self.params[name]
            except WaitTimeout:
                continue
        raise WaitTimeout(f"no PARAM_VALUE for {name}")

    def set_param(self, name: str, value: float, ptype: int | None = None,
                  wait: bool = True, retries: int = 2, sim_s: float = 5.0) -> float | int:
        """PARAM_SET and wait for the echo; returns the value the vehicle reports and raises
        LinkError if it differs (PX4 refuses silently: the echo carries the old value).
        ``ptype`` None: the vehicle's own type for it (one PARAM_REQUEST_READ first)."""
        return self.set_params({name: value}, ptype, wait, retries, sim_s)[name]

    def set_params(self, values: dict[str, float], ptype: int | None = None,
                   wait: bool = True, retries: int = 2, sim_s: float = 5.0) -> dict:
        """Several PARAM_SETs at once (one round trip: the lambdas of a multi-motor fault
        land within the same few ms of sim time), each checked against its echo."""
        types = {n: ptype if ptype is not None else self.param_types.get(n) for n in values}
        for n in [n for n, t in types.items() if t is None]:
            self.get_param(n)
            types[n] = self.param_types[n]
        todo, got = dict(values), {}
        for _ in range(retries + 1):
            for n in todo:
                self.params.pop(n, None)
                self.conn.mav.param_set_send(self.sysid, 1, n.encode(),
                                             encode_param(todo[n], types[n]), types[n])
            if not wait:
                return dict(values)
            try:
                self.wait(lambda: all(n in self.params for n in todo), sim_s,
                          f"PARAM_VALUE {', '.join(todo)}", min_wall_s=REPLY_MIN_WALL_S)
            except WaitTimeout:
                pass
            for n in [n for n in todo if n in self.params]:
                got[n] = v = self.params[n]
                if abs(v - todo[n]) > 1e-5 * max(1.0, abs(todo[n])):
                    raise LinkError(f"parameter {n}: set {todo[n]}, vehicle kept {v}")
                del todo[n]
            if not todo:
                return got
        raise WaitTimeout(f"no PARAM_VALUE echo for {', '.join(todo)}")

    # ---- missions ---------------------------------------------------------------------
    def upload_mission(self, items: list[dict], sim_s: float = 30.0,
                       resend_s: float = 1.0, mission_type: int = 0) -> None:
        """Upload MISSION_ITEM_INTs (dicts with frame, command, p1..p4, x, y, z) answering
        the vehicle's MISSION_REQUEST_INT by seq until its MISSION_ACK. Until the first
        request, the COUNT is sent again every ``resend_s`` [s sim] (a lost datagram); once
        the transfer runs it never is (a COUNT restarts an upload): the vehicle asks again
        for an item it misses, as PX4 does. ``mission_type``: MAV_MISSION_TYPE (0 mission,
        1 geofence, 2 rally points)."""
        self.mission_requests.clear()
        self.mission_acks.clear()
        t_end, w_min = None, time.monotonic() + 10 * REPLY_MIN_WALL_S
        asked = False
        self.conn.mav.mission_count_send(self.sysid, 1, len(items), mission_type)
        while not self.mission_acks:
            if t_end is not None and self.t >= t_end and time.monotonic() >= w_min:
                raise WaitTimeout("mission upload: no MISSION_ACK")
            try:
                self.wait(lambda: self.mission_requests or self.mission_acks, resend_s,
                          "a MISSION_REQUEST_INT", wall_s=10.0, min_wall_s=REPLY_MIN_WALL_S)
            except WaitTimeout:
                if not asked:
                    self.conn.mav.mission_count_send(self.sysid, 1, len(items), mission_type)
                continue
            finally:
                if t_end is None and self.window_t is not None:
                    t_end = self.window_t + sim_s    # from the vehicle's present at the COUNT
            if self.mission_acks:
                break
            seq = self.mission_requests.pop(0)
            asked = True
            if 0 <= seq < len(items):
                it = items[seq]
                self.conn.mav.mission_item_int_send(
                    self.sysid, 1, seq, it["frame"], it["command"], 0, 1,
                    it.get("p1", 0.0), it.get("p2", 0.0), it.get("p3", 0.0),
                    it.get("p4", math.nan), it.get("x", 0), it.get("y", 0),
                    it.get("z", 0.0), mission_type)
        if self.mission_acks[-1] != mavlink.MAV_MISSION_ACCEPTED:
            last = f" ({self.texts[-1][2]})" if self.texts else ""
            raise LinkError(f"mission upload refused: MISSION_ACK type "
                            f"{self.mission_acks[-1]}{last}")
        self.reached.clear()
        self.mission_state = 0

    # ---- geodesy (the vehicle's own: WGS-84 around home) -------------------------------
    def home_frame(self) -> Home:
        """`Home` at the vehicle's HOME_POSITION (LinkError before one came)."""
        if self.home is None:
            raise LinkError("vehicle sent no HOME_POSITION")
        return Home(*self.home)

    def local_of(self, lat: float, lon: float) -> tuple[float, float]:
        """(north, east) [m] in the vehicle's local frame of a point at lat/lon [deg]."""
        n, e, _ = self.home_frame().lla_to_ned(lat, lon, self.home[2])
        hn, he, _ = self.home_ned
        return n + hn, e + he

    def global_of(self, n: float, e: float) -> tuple[float, float]:
        """(lat, lon) [deg] of a point (north, east) [m] in the vehicle's local frame."""
        hn, he, _ = self.home_ned
        lat, lon, _ = self.home_frame().ned_to_lla(n - hn, e - he, 0.0)
        return lat, lon
