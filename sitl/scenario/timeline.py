"""The timeline engine: runs a scenario's steps in order over a `VehicleClient`, fires the
scheduled steps when their trigger comes, and records what it did in a `RunRecord`.

All timing is the vehicle's sim time (``client.t`` [s], from time_boot_ms), never wall time,
so a run means the same at --speed 1 and --speed max. ``at`` and the ``time`` event count
from the scenario start ``t0`` (client connected and set up).
"""
from __future__ import annotations

import contextlib
import math

from sitl.mission.items import NAV_CMDS
from sitl.scenario.client import LinkError, VehicleClient, mavlink
from sitl.scenario.expect import RunRecord
from sitl.scenario.plan import as_dicts
from sitl.scenario.schema import EventSpec, Scenario, Step, Waypoint

MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
MAV_FRAME_MISSION = 2
FAILURE_UNIT_SYSTEM_MOTOR = 101
FAILURE_TYPE_OK, FAILURE_TYPE_OFF, FAILURE_TYPE_WRONG = 0, 1, 4
ARRIVED_SPEED = 0.5     # [m/s] "arrived" also needs the vehicle nearly stopped
TAKEOFF_TOL = 0.5       # [m] takeoff_complete: within this of the target height
COARSE_STEP_S = 0.5     # [s sim] lockstep grant while only time is waited for


class TimelineError(Exception):
    """A step could not be carried out (wait timed out, command refused, link lost)."""


class Timeline:
    def __init__(self, client: VehicleClient, scenario: Scenario, rec: RunRecord):
        self.c = client
        self.sc = scenario
        self.rec = rec
        self.pending = list(scenario.schedule)
        self.target: tuple[float, float, float] | None = None  # (n, e, alt) last goto/takeoff
        self.takeoff_alt: float | None = None
        # Timeline times count from the start of the scenario (the vehicle's sim time when
        # the client is connected and set up): at --speed max the vehicle may have run for
        # a variable few seconds by then, and `at: 15` must mean the same in every run.
        self.t0 = client.t
        self.t_limit = self.t0 + scenario.timeout
        rec.start_t = self.t0
        self._in_schedule = False
        self._seq_of_wp: dict[int, int] = {}
        self._last_wp_seq: int | None = None
        self._at_s: float | None = None    # [s sim] the `at` the timeline waits for
        client.lockstep_stop = self._next_stop

    @contextlib.contextmanager
    def _coarse(self):
        """Lockstep, waiting for an `at` with no event-triggered step pending: nothing needs
        a look between the exact stops (`_next_stop`), so grant up to COARSE_STEP_S at a
        time (fewer round trips; the flight is the same)."""
        c = self.c
        fine = c.lockstep_ms
        if fine and not any(st.on is not None and st.at is None for st in self.pending):
            c.lockstep_ms = max(fine, int(COARSE_STEP_S * 1000))
        try:
            yield
        finally:
            c.lockstep_ms = fine

    def _next_stop(self) -> float | None:
        """Lockstep: the next sim time [s] a step is due at (`at`), granted exactly."""
        times = [self.t0 + st.at for st in self.pending if st.at is not None]
        if self._at_s is not None:
            times.append(self._at_s)
        times = [t for t in times if t > self.c.t]
        return min(times) if times else None

    # ---- geometry -----------------------------------------------------------------
    def _home(self) -> tuple[float, float, float]:
        if self.c.home is None:
            raise TimelineError("vehicle sent no HOME_POSITION")
        return self.c.home

    def local(self, wp: Waypoint) -> tuple[float, float, float]:
        """(n, e, alt above home) of a waypoint."""
        if wp.n is not None:
            return wp.n, wp.e, wp.alt
        self._home()
        n, e = self.c.local_of(wp.lat, wp.lon)
        return n, e, wp.alt

    def global_(self, wp: Waypoint) -> tuple[int, int, float]:
        """(lat degE7, lon degE7, alt above home) of a waypoint."""
        if wp.lat is not None:
            return round(wp.lat * 1e7), round(wp.lon * 1e7), wp.alt
        self._home()
        lat, lon = self.c.global_of(wp.n, wp.e)
        return round(lat * 1e7), round(lon * 1e7), wp.alt

    # ---- events -------------------------------------------------------------------
    def happened(self, ev: EventSpec) -> bool:
        c = self.c
        for name, val in ev.names:
            if name == "armed" and c.armed or name == "disarmed" and not c.armed:
                return True
            if name == "in_air" and c.landed_state in (2, 3, 4) and -c.d > 0.3:
                return True
            if name == "landed" and c.landed_after_air:
                return True
            if name == "crash" and self.crash_seen():
                return True
            if name == "takeoff_complete" and self.takeoff_alt is not None \
                    and -c.d >= self.takeoff_alt - TAKEOFF_TOL:
                return True
            if name == "mission_complete" and self.mission_complete():
                return True
            if name == "mission_item_reached" and self._reached_wp(val):
                return True
            if name == "mode" and c.mode == val:
                return True
            if name == "altitude_above" and -c.d > val or name == "altitude_below" and -c.d < val:
                return True
            if name == "arrived" and self.target is not None:
                n, e, alt = self.target
                if math.dist((c.n, c.e, -c.d), (n, e, alt)) <= val and \
                        math.hypot(*c.vel) < ARRIVED_SPEED:
                    return True
            if name == "time" and c.t >= self.t0 + val:
                return True
        return False

    def _reached_wp(self, k: int) -> bool:
        seq = next((s for s, i in self._seq_of_wp.items() if i == k), None)
        return seq is not None and seq in self.c.reached

    def mission_complete(self) -> bool:
        if self.rec.mission_start_t is None:
            return False
        done = self.c.mission_state == 5 or (self._last_wp_seq is not None
                                             and self._last_wp_seq in self.c.reached)
        if done and self.rec.mission_complete_t is None:
            self.rec.mission_complete_t = self.c.reached.get(self._last_wp_seq, self.c.t)
        return done

    def crash_seen(self) -> bool:
        """A crash reported by the vehicle, or what telemetry shows: on the ground badly
        tilted, or hitting it fast (the final verdict comes from the ground truth)."""
        c = self.c
        if c.crashed_t is not None:
            self.rec.crash_reported_t = c.crashed_t
            return True
        h = -c.d
        roll, pitch, _ = c.att
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch)))))
        return h < 0.5 and (tilt > 60.0 or c.vel[2] > 4.0)

    # ---- running ------------------------------------------------------------------
    def _tick(self) -> None:
        """Called on every pump: record mission completion, fire due scheduled steps."""
        self.mission_complete()
        if self._in_schedule or not self.pending:
            return
        self._in_schedule = True
        try:
            for st in list(self.pending):
                if (st.at is not None and self.c.t >= self.t0 + st.at) or \
                        (st.on is not None and st.at is None and self.happened(st.on)):
                    self.pending.remove(st)
                    self.do(st)
        finally:
            self._in_schedule = False

    def wait(self, pred, timeout: float, what: str, key: str) -> None:
        remaining = self.t_limit - self.c.t
        if remaining <= 0:
            raise TimelineError(f"{key}: scenario timeout {self.sc.timeout:g} s reached before {what}")
        ok = self.c.wait_until(pred, timeout_sim=min(timeout, remaining), on_pump=self._tick)
        if not ok:
            if timeout >= remaining:
                raise TimelineError(f"{key}: scenario timeout {self.sc.timeout:g} s reached "
                                    f"waiting for {what}")
            raise TimelineError(f"{key}: {what} did not happen within {timeout:g} s")

    def run(self) -> None:
        for st in self.sc.timeline:
            if st.at is not None:
                self._at_s = self.t0 + st.at
                with self._coarse():
                    self.wait(lambda: self.c.t >= self.t0 + st.at, math.inf, f"t={st.at:g} s",
                              st.key)
                self._at_s = None
            elif st.after is not None:
                t0 = self.c.t
                self.wait(lambda: self.c.t >= t0 + st.after, math.inf,
                          f"{st.after:g} s delay", st.key)
            if st.on is not None:
                self.wait(lambda: self.happened(st.on), st.timeout, str(st.on), st.key)
            self.do(st)
            self._tick()

    def do(self, st: Step) -> None:
        """Carry out one step's action and record it."""
        a, args, c = st.action, st.args, self.c
        detail = ""
        try:
            if a == "wait":
                self.wait(lambda: self.happened(args["event"]), st.timeout, str(args["event"]),
                          st.key)
                detail = str(args["event"])
            elif a == "arm":
                c.arm(args["force"])
            elif a == "disarm":
                c.disarm(args["force"])
            elif a == "takeoff":
                # As MAVSDK does: the altitude goes in MIS_TAKEOFF_ALT, the command has NaNs.
                c.set_param("MIS_TAKEOFF_ALT", args["alt"], mavlink.MAV_PARAM_TYPE_REAL32)
                nan = math.nan
                c.command(mavlink.MAV_CMD_NAV_TAKEOFF, nan, nan, nan, nan, nan, nan, nan)
                self.takeoff_alt = args["alt"]
                self.target = (c.n, c.e, args["alt"])
                self.rec.route.append((c.n, c.e))
                detail = f"{args['alt']:g} m"
            elif a == "land":
                c.command(mavlink.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)
                self._altitude_change()
            elif a == "rtl":
                c.set_mode("RTL")
                self.rec.route.append(tuple(c.home_ned[:2]))
                self._altitude_change()
            elif a == "hold":
                c.set_mode("HOLD")
            elif a == "mode":
                c.set_mode(args["mode"])
                if args["mode"] in ("LAND", "RTL"):
                    self._altitude_change()
            elif a == "mission":
                self._mission(args)
                detail = f"{len(self.rec.waypoints)} waypoints"
                if args["start"]:
                    self._start_mission()
            elif a == "start_mission":
                self._start_mission()
            elif a == "goto":
                n, e, alt = self.local(args["target"])
                self._reposition(args["target"], args["yaw"])
                self.target = (n, e, alt)
                self.rec.route.append((n, e))
                detail = f"n={n:.1f} e={e:.1f} alt={alt:.1f}"
            elif a == "yaw":
                n, e, alt = self.target if self.target else (c.n, c.e, -c.d)
                self._reposition(Waypoint(alt, n=n, e=e), args["yaw"])
                detail = f"{args['yaw']:g} deg"
            elif a == "speed":
                c.command(mavlink.MAV_CMD_DO_CHANGE_SPEED, 1, args["speed"], -1)
            elif a in ("param", "wind", "gust"):
                for name, val in args["values"].items():
                    c.set_param(name, val)
                detail = ", ".join(f"{k}={v}" for k, v in args["values"].items())
            elif a == "lambda":
                # The first lambda step is the fault onset, even at 1.0 (a campaign's
                # healthy reference run is judged over the same window); the runner refines
                # it from the truth log's lambda columns when they show the change.
                self._fault()
                if args["duration"]:
                    # A transient fault: INJECT_FAILURE WRONG (param4 = lambda) with param5 =
                    # duration, so the vehicle ends it in its own sim time.
                    for m, lam in args["values"].items():
                        c.command(mavlink.MAV_CMD_INJECT_FAILURE, FAILURE_UNIT_SYSTEM_MOTOR,
                                  FAILURE_TYPE_WRONG, m, lam, args["duration"])
                else:
                    c.set_params_float({f"SIM_MOT{m}_LAMBDA": lam
                                        for m, lam in args["values"].items()})
                detail = ", ".join(f"lambda{m}={v:g}" for m, v in args["values"].items())
                if args["duration"]:
                    detail += f" for {args['duration']:g} s"
            elif a in ("fail_motor", "clear_motor"):
                ftype = FAILURE_TYPE_OFF if a == "fail_motor" else FAILURE_TYPE_OK
                if a == "fail_motor":
                    self._fault()
                for m in args["motors"]:
                    # param5 = duration: the vehicle clears the failure in its own sim time.
                    c.command(mavlink.MAV_CMD_INJECT_FAILURE, FAILURE_UNIT_SYSTEM_MOTOR, ftype, m,
                              0, args["duration"])
                detail = "motors " + ",".join(map(str, args["motors"]))
                if args["duration"]:
                    detail += f" for {args['duration']:g} s"
            elif a == "failure":
                self._fault()
                c.command(mavlink.MAV_CMD_INJECT_FAILURE, args["unit"], args["type"],
                          args["instance"], args["value"], args["duration"])
                detail = f"unit {args['unit']} type {args['type']}"
        except LinkError as e:
            raise TimelineError(f"{st.key} {a}: {e}") from None
        self.rec.actions.append((c.t, st.key, a or "delay", detail))
        if st.label:
            self.rec.labels[st.label] = c.t

    def _fault(self) -> None:
        if self.rec.fault_t is None:
            self.rec.fault_t = self.c.t

    def _altitude_change(self) -> None:
        if self.rec.fault_t is not None and self.rec.altitude_end_t is None:
            self.rec.altitude_end_t = self.c.t

    def _reposition(self, wp: Waypoint, yaw_deg: float | None) -> None:
        lat, lon, alt = self.global_(wp)
        yaw = math.radians(yaw_deg) if yaw_deg is not None else math.nan
        self.c.command_int(mavlink.MAV_CMD_DO_REPOSITION, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                           -1, mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, yaw, lat, lon, alt)

    def _mission(self, args: dict) -> None:
        if "plan" in args:
            return self._plan(args["items"])
        items = []
        if args["speed"] is not None:  # as MAVSDK uploads a speed change
            items.append({"frame": MAV_FRAME_MISSION, "command": mavlink.MAV_CMD_DO_CHANGE_SPEED,
                          "p1": 1, "p2": args["speed"], "p3": -1, "p4": 0, "z": math.nan})
        self._seq_of_wp = {}
        wps = []
        for k, wp in enumerate(args["waypoints"]):
            lat, lon, alt = self.global_(wp)
            self._seq_of_wp[len(items)] = k
            items.append({"frame": MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                          "command": mavlink.MAV_CMD_NAV_WAYPOINT, "p1": args["hold"],
                          "p2": args["acceptance_radius"], "p3": 0, "p4": math.nan,
                          "x": lat, "y": lon, "z": alt})
            wps.append(self.local(wp))
        self.c.upload_mission(items)
        self._last_wp_seq = len(items) - 1
        self.rec.waypoints = wps
        self.rec.route.extend((n, e) for n, e, _ in wps)
        self.rec.mission_start_t = None
        self.rec.mission_complete_t = None

    def _plan(self, plan) -> None:
        """A QGC plan: its mission, then its fence and rally points (mission types 1, 2)."""
        self.c.upload_mission(as_dicts(plan.mission))
        for items, mtype in ((plan.fence, 1), (plan.rally, 2)):
            if items:
                self.c.upload_mission(as_dicts(items), mission_type=mtype)
        self._home()
        self._seq_of_wp, wps = {}, []
        for it in plan.mission:
            if it.command == mavlink.MAV_CMD_NAV_WAYPOINT:
                self._seq_of_wp[it.seq] = len(wps)
                n, e = self.c.local_of(it.x * 1e-7, it.y * 1e-7)
                wps.append((n, e, it.z))
        nav = [it.seq for it in plan.mission if it.command in NAV_CMDS]
        self._last_wp_seq = nav[-1] if nav else None
        self.rec.waypoints = wps
        self.rec.route.extend((n, e) for n, e, _ in wps)
        self.rec.mission_start_t = None
        self.rec.mission_complete_t = None

    def _start_mission(self) -> None:
        if not self.rec.waypoints:
            raise TimelineError("start_mission: no mission uploaded")
        self.c.set_mode("MISSION")
        self.rec.mission_start_t = self.c.t
