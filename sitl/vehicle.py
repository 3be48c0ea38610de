"""One simulated vehicle: parameters, model, sensors, commander, controller, faults,
failsafes and battery, wired into one tick. No I/O: the MAVLink node, the Zenoh bridge and
the logs drive and read it through `sitl.api.VehicleView` only, which the last section of
this class implements by delegating to the parts.

Tick order (one direction): commander (outer rate) -> controller -> allocation -> faults
(Lambda, applied by the model on this step) -> physics -> state.
"""
from __future__ import annotations

import collections
import functools
import operator
from typing import Callable

from sitl import paramdefs
from sitl.api import BatteryReading, Event, MissionItem, Mode, OffboardSetpoint, Result, Severity
from sitl.battery import Battery
from sitl.commander import Commander
from sitl.commander.landing import LIFTOFF_HEIGHT
from sitl.control.controller import Controller
from sitl.control.diagnosis import Diagnosis
from sitl.failsafe import FailsafeMonitor, apply as apply_failsafe
from sitl.failure_reactions import Reactions, battery_reading, estimator_flags
from sitl.failures import RC_SIGNAL, Failures
from sitl.model.frames import Home, LiveState
from sitl.model.mixer import Mixer
from sitl.model.plant import plant_from_config
from sitl.model.wind import wind_from_params
from sitl.params import ParamStore
from sitl.sensors import Sensors
from sitl.sensors.models import SensorModels
from sitl.sensors.wind_estimate import WindEstimator

# Controller monitors -> events: (severity, text, data key, value) when a motor is named,
# then when it is cleared.
_FTC_REPORT = ((Severity.CRITICAL, "motor {} lost: spinning, yaw given up", "ftc", True),
               (Severity.INFO, "rotor-loss mode off", "ftc", False))
_YAW_REPORT = ((Severity.CRITICAL, "motor {} saturated: yaw authority lost", "yaw_authority",
                False),
               (Severity.INFO, "yaw authority regained", "yaw_authority", True))

DIAG_SEED = 1_000_003   # offset of the motor estimator's IMU noise seed


def _reads(path: str) -> property:
    """A read-only property giving ``self.<path>`` (e.g. "commander.mode"): the
    `VehicleView` read-outs that are a part's attribute as it is."""
    return property(operator.attrgetter(path), doc=f"``{path}`` (read-only)")


def _calls(part: str, fn):
    """A facade method delegating to ``self.<part>.<fn>``, with fn's signature."""
    name = fn.__name__

    @functools.wraps(fn)
    def call(self, *args, **kw):
        return getattr(getattr(self, part), name)(*args, **kw)
    return call


def _div(rate_hz: int, loop_hz: int) -> int:
    """Physics steps per loop update (>= 1)."""
    return 1 if loop_hz <= 0 else max(1, int(round(rate_hz / loop_hz)))




class Vehicle:
    def __init__(self, cfg, instance: int = 0, seed: int = 0,
                 offset_ne: tuple[float, float] = (0.0, 0.0)) -> None:
        """cfg: validated Config; instance: 0-based (sysid 1 + instance); seed: for noise
        models; offset_ne [m]: spawn point north/east of the configured home. As in PX4
        SITL, each vehicle's local NED frame starts at its own spawn point (its home)."""
        self.cfg, self.instance, self.sysid, self.seed = cfg, instance, 1 + instance, seed
        self.params = ParamStore(paramdefs.ALL)
        self.params.update(cfg.params.items())
        base = Home.from_config(cfg)
        lat, lon, _ = base.ned_to_lla(float(offset_ne[0]), float(offset_ne[1]), 0.0)
        self.home = Home(lat, lon, base.alt_amsl)
        self.model = plant_from_config(cfg)
        rate = cfg["physics.rate_hz"]
        self.dt_us = int(round(1e6 / rate))
        self.dt = self.dt_us * 1e-6
        self.t_us = 0
        self._outer_div = _div(rate, cfg["control.pos_rate_hz"])
        self._outer_cnt = 0
        dt_outer = self.dt * self._outer_div
        self.mixer = Mixer(self.model.l, self.model.d)
        self.controller = Controller(self.model.af, self.mixer, self.params, self.dt, dt_outer,
                                     _div(rate, cfg["control.att_rate_hz"]),
                                     _div(rate, cfg["control.rate_rate_hz"]))
        self.state = LiveState().bind(self.model, self.home)
        self.state.refresh(0)
        self._listeners: list[Callable[[Event], None]] = []
        self.events: collections.deque[Event] = collections.deque(maxlen=500)
        self.failsafe = FailsafeMonitor(self.params)
        self.commander = Commander(self.params, self.home, self.model.m, self.model.g,
                                   self.model.f_max, dt_outer, self.emit, self.failsafe)
        self.battery = Battery.from_config(cfg, self.params)
        self._dt_outer = dt_outer
        self._yaw_lost = 0
        self._ftc_motor = 0
        self._td_worst = 0.0    # [m/s] worst touchdown since last above LIFTOFF_HEIGHT
        # motor Lambda (timed, in sim time) and PX4's sensor/system failures
        self.failures = Failures(self.params, self.model, self.emit)
        self.wind = wind_from_params(self.params, cfg.section("wind"), seed)
        # the vehicle's own wind estimate (WIND_COV), sampled by the I/O layer
        self.wind.estimate = WindEstimator(self.model.m, self.model.af.k_t, self.state)
        self.failures.reactions = Reactions()   # to GPS and battery failures (PX4's)
        # sampled lazily by the I/O layer (at each message's rate), never on the tick;
        # a `sitl.api.SensorView`, part of the I/O layers' interface as it is
        models = SensorModels(cfg.section("sensors"), seed, self.home)   # bias, drift, GPS
        self.sensors = Sensors(cfg.section("sensors"), seed, self.home, self.state,
                               self.failures, models)
        # what control, the commander and the state messages fly on: the truth, or the
        # onboard estimator's `NavState` (estimator.source: ekf)
        self.nav = self.state
        if cfg["estimator.source"] == "ekf":
            from sitl.sensors.estimator import Estimator  # opt-in: not imported otherwise
            self.nav = Estimator({**cfg.section("sensors"), **cfg.section("estimator")},
                                 seed, self.home, self.state, self.failures,
                                 rate, models).nav
            self.sensors.use_estimate(self.nav)
        # --- issue 14: motor diagnosis (lam_hat from commands + IMU; mode 3 allocates with it)
        # Its IMU draws its own noise stream: `self.sensors` is sampled by the I/O layer
        # when clients listen (wall-clock dependent), which must never change the flight.
        imu = Sensors(cfg.section("sensors"), seed + DIAG_SEED, self.home,
                      self.state, self.failures, models)
        self.controller.use_diagnosis(Diagnosis(self.model.af, self.mixer, self.dt, imu,
                                                cfg.section("sensors"), self.params,
                                                self.emit))

    # --- events -------------------------------------------------------------------------
    def subscribe(self, fn: Callable[[Event], None]) -> None:
        self._listeners.append(fn)

    def emit(self, severity: Severity, text: str, kind: str = "", **data) -> None:
        ev = Event(self.t_us, Severity(severity), text, kind, data)
        self.events.append(ev)
        for fn in self._listeners:
            fn(ev)

    # --- faults -------------------------------------------------------------------------
    def set_fault(self, motor: int, lam: float, duration_s: float = 0.0) -> str | None:
        """Set motor `motor` (1..4) effectiveness to lam from the next step; with
        duration_s > 0 [s sim] the previous value comes back after that much sim time
        (`sitl.failures.Failures.set_fault`). Returns None, or the reason it was refused."""
        return self.failures.set_fault(self.t_us, motor, lam, duration_s)

    # --- the tick -----------------------------------------------------------------------
    def tick(self) -> None:
        """One physics step of dt."""
        fl = self.failures
        if self.t_us >= fl.next_end_us:
            fl.end_due(self.t_us)
        if fl.pending_lambda:
            fl.apply_lambda()
        self._outer_cnt -= 1
        outer = self._outer_cnt <= 0
        if outer:
            self._outer_cnt = self._outer_div
            self.commander.update(self.nav, self.t_us, self.controller.thrust)
        f = self.controller.update(self.nav, self.commander.sp, outer)
        if self.wind.on:
            self.model.set_wind(self.wind.step(self.t_us, self.dt, self.state))
        self.model.step(f, self.dt)
        self.t_us += self.dt_us
        self.state.refresh(self.t_us)
        if self.nav is not self.state:
            self.nav.step()         # the onboard estimator, on the new truth
        if outer:
            self._outer_checks()

    def run_until(self, t_us: int) -> None:
        """Tick until sim time reaches t_us [us]."""
        tick = self.tick
        while self.t_us < t_us:
            tick()

    def _outer_checks(self) -> None:
        c, st = self.commander, self.state
        self.battery.step(st.f_actual, self._dt_outer)
        td = self.model.take_touchdown_peak()
        if td > self._td_worst:
            self._td_worst = td
        elif -st.pos_ned[2] > LIFTOFF_HEIGHT:
            self._td_worst = 0.0
        fl = self.failures
        rx = fl.reactions
        # the failsafes judge what the vehicle believes (PX4 flies and failsafes on its
        # estimate); the crash's touchdown speed is the physics'
        for fs in self.failsafe.step(self.t_us, self.nav, c.armed, c.mode, c.landed_state,
                                     battery_remaining=rx.battery_remaining(
                                         fl, self.battery.remaining,
                                         self.params["BAT_CRIT_THR"]),
                                     touchdown_speed=td,
                                     last_setpoint_us=c.last_setpoint_us,
                                     home_ned=c.home_ned, last_sticks_us=c.sticks.t_us) + (
                rx.step(fl, self.t_us, c, not st.on_ground,
                        not self.failsafe.manual_lost(self.t_us, c.sticks.t_us))
                if fl.active else []):
            self.emit(fs.severity, fs.text, fs.event_kind, failsafe=fs.kind)
            apply_failsafe(fs, c)
        c.geofence_step()       # the stored fence (issue 11)
        self._ftc_motor = self._report_motor(self._ftc_motor,
                                             self.controller.ftc_engaged_motor, _FTC_REPORT)
        self._yaw_lost = self._report_motor(
            self._yaw_lost, self.controller.yaw_lost_motor if c.armed else 0, _YAW_REPORT)

    def _report_motor(self, was: int, now: int, report) -> int:
        """One "fault" event when a controller monitor's motor (0: none) changes."""
        if now != was:
            sev, text, key, value = report[0] if now else report[1]
            data = {"motor": now, key: value} if now else {key: value}
            self.emit(sev, text.format(now), "fault", **data)
        return now

    # === VehicleView (sitl.api): what the I/O layers may read and call ===================
    # Delegations only, to the commander (commands, modes, mission storage and progress),
    # the failsafe monitor (link liveness, crash, geofence), the battery and the model;
    # `sensors` (set in __init__) is a member as it is. The MAVLink node, the Zenoh bridge
    # and the logs use nothing else.

    # --- commands -> commander
    def arm(self, force: bool = False) -> Result:
        return self.commander.arm(force=force)

    def disarm(self, force: bool = False) -> Result:
        return self.commander.disarm(force=force)

    def kill(self) -> Result:
        return self.commander.kill()

    def set_mode(self, mode: Mode) -> Result:
        return self.commander.set_mode(mode)

    def takeoff(self, alt_rel: float | None = None) -> Result:
        return self.commander.takeoff(alt_rel)

    def land(self) -> Result:
        return self.commander.land()

    def rtl(self) -> Result:
        return self.commander.rtl()

    def hold(self) -> Result:
        return self.commander.hold()

    def goto(self, n: float, e: float, d: float, yaw: float | None = None) -> Result:
        return self.commander.goto(n, e, d, yaw)

    def set_speed(self, speed: float) -> Result:
        return self.commander.set_speed(speed)

    def set_home(self, ned) -> Result:
        return self.commander.set_home(ned)

    def mission_check(self, item: MissionItem) -> str | None:
        return self.commander.mission_check(item)

    def mission_set(self, items: list[MissionItem]) -> Result:
        return self.commander.mission_set(items)

    def mission_clear(self) -> Result:
        return self.commander.mission_clear()

    def mission_start(self, seq: int | None = None) -> Result:
        return self.commander.mission_start(seq)

    def mission_set_current(self, seq: int) -> Result:
        return self.commander.mission_set_current(seq)

    # --- link inputs -> commander and the link-loss failsafes (wall_s [s] of arrival)
    def offboard_setpoint(self, sp: OffboardSetpoint, wall_s: float) -> None:
        self.commander.offboard_setpoint(sp)
        self.failsafe.offboard_setpoint(self.t_us, wall_s)

    def manual_control(self, roll: float, pitch: float, yaw: float, throttle: float,
                       wall_s: float) -> None:
        if self.failures.type_of(RC_SIGNAL):
            return      # the RC receiver is failed (INJECT_FAILURE): nothing arrives
        self.commander.manual_control(roll, pitch, yaw, throttle)
        self.failsafe.manual_control(wall_s)

    def gcs_heartbeat(self, wall_s: float) -> None:
        self.failsafe.gcs_heartbeat(self.t_us, wall_s)

    def link_wall_time(self, wall_s: float) -> None:
        self.failsafe.wall_now(wall_s)
        self.commander.follow_wall_time(wall_s)

    # --- read-outs (read-only; the string names the part and attribute read)
    mode = _reads("commander.mode")                        # Mode
    armed = _reads("commander.armed")                      # bool
    landed_state = _reads("commander.landed_state")        # LandedState
    home_ned = _reads("commander.home_ned")                # [m] arming home, local NED
    prearm_ok = _reads("commander.prearm_ok")              # bool
    mission_items = _reads("commander.mission_items")      # list[MissionItem]
    mission_current = _reads("commander.mission_current")  # int
    mission_state = _reads("commander.mission_state")      # MISSION_STATE
    crashed = _reads("failsafe.crashed")                   # bool, latched until re-armed
    crash_reason = _reads("failsafe.crash_reason")         # str
    f_max = _reads("model.f_max")                          # [N] per motor
    # [m/s] the worst vertical speed at ground contact as the model saw it (a bounce or a
    # hop cannot hide it) since the vehicle was last above LIFTOFF_HEIGHT; 0 in the air
    touchdown_speed = _reads("_td_worst")

    def geofence_status(self) -> tuple[bool, bool]:
        """(enabled, breached) of GF_MAX_HOR/VER_DIST and of the stored fence together."""
        on, breached = self.failsafe.geofence_status()
        f = self.commander.fence_status()
        fence_on = bool(self.commander.fence_items) and self.params["GF_ACTION"] != 0
        return on or fence_on, breached or (fence_on and f.breached)

    def battery_reading(self) -> BatteryReading:
        return battery_reading(self.battery, self.params, self.failures)

    @property
    def wind_ned(self) -> tuple[float, float, float]:
        """[m/s] true wind at the vehicle, NED (`sitl.model.wind`)."""
        return self.wind.wind_ned

    # --- issue 14: motor diagnosis ---
    @property
    def diagnosis(self):
        """The motor estimator's belief (sitl.api.MotorDiagnosis); None while FD_EST_EN 0."""
        return self.controller.diag.diagnosis()

    # --- issue 13: wind estimate, sensor and system failure injection ---
    def wind_estimate(self):
        """(wind_ned [m/s], var_horiz, var_vert [m^2/s^2]): the vehicle's estimate."""
        return self.wind.estimate.update()

    def inject_failure(self, unit: int, ftype: int, value: float = 0.0,
                       duration_s: float = 0.0) -> None:
        self.failures.inject(self.t_us, unit, ftype, value, duration_s)

    def failure_type(self, unit: int) -> int:
        return self.failures.type_of(unit)

    def estimator_flags(self) -> int:
        return estimator_flags(self.failures.reactions, self.failures)

    def injected_failures(self) -> tuple[str, ...]:
        """Active injected failures other than motor effectiveness (that is `state.lam`),
        as "unit:type" (`sitl.failures`)."""
        return self.failures.names()

    # --- issue 11: camera, gimbal, outputs; the landing sequence ---
    payload = _reads("commander.payload")                  # sitl.payload.Payload

    def mission_land_start(self) -> Result:
        return self.commander.mission_land_start()

    # --- issue 12: log topics ---
    rates_setpoint = _reads("controller.rate_sp")          # [rad/s] FRD
    armed_time_us = _reads("commander.ground.t_armed_us")  # [us]
    ftc_motor = _reads("controller.ftc_engaged_motor")     # 0 or 1..4

    @property
    def attitude_setpoint(self):
        return (self.controller.q_sp, self.controller.thrust)

    @property
    def trajectory_setpoint(self):
        sp = self.commander.sp
        return (sp.x, sp.y, sp.z, sp.vx, sp.vy, sp.vz, sp.ax, sp.ay, sp.az, sp.yaw, sp.yawspeed)

    @property
    def position_control_output(self):
        pos = self.controller.pos
        return (pos.vel_sp, pos.acc_sp)

    @property
    def sticks(self):
        s = self.commander.sticks
        return (s.roll, s.pitch, s.yaw, s.throttle, s.t_us)

    # --- issue 11: fence, rally, orbit, follow ---
    fence_check = _calls("commander", Commander.fence_check)      # (item) -> reason | None
    fence_set = _calls("commander", Commander.fence_set)          # (items) -> Result
    fence_clear = _calls("commander", Commander.fence_clear)      # () -> Result
    fence_items = _reads("commander.fence_items")      # list[MissionItem]
    fence_status = _calls("commander", Commander.fence_status)    # () -> FENCE_STATUS fields
    rally_check = _calls("commander", Commander.rally_check)      # (item) -> reason | None
    rally_set = _calls("commander", Commander.rally_set)          # (items) -> Result
    rally_clear = _calls("commander", Commander.rally_clear)      # () -> Result
    rally_items = _reads("commander.rally_items")      # list[MissionItem]
    orbit = _calls("commander", Commander.orbit)
    orbit_status = _calls("commander", Commander.orbit_status)    # () -> (r, n, e, d) | None
    follow_target = _calls("commander", Commander.follow_target)  # (ned, vel_ned, wall_s)
