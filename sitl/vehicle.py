"""One simulated vehicle: parameters, model, commander, controller, faults, failsafes and
battery, wired into one tick. No I/O: the MAVLink node and the app drive it through the
`Commander` methods and read `state` (see sitl/api.py).

Tick order (one direction): commander (outer rate) -> controller -> allocation -> faults
(Lambda, applied by the model on this step) -> physics -> state.
"""
from __future__ import annotations

import collections
from typing import Callable

from sitl import paramdefs
from sitl.api import Event, Severity
from sitl.battery import Battery
from sitl.commander import Commander
from sitl.control.controller import Controller
from sitl.failsafe import FailsafeMonitor, apply as apply_failsafe
from sitl.model.frames import Home, LiveState
from sitl.model.mixer import Mixer
from sitl.model.plant import plant_from_config
from sitl.params import ParamStore

_LAMBDA = {f"SIM_MOT{i}_LAMBDA": i for i in (1, 2, 3, 4)}
_NEVER = 1 << 62        # [us] no timed fault pending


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
        self._pending_lambda: dict[int, float] = {}
        # Timed faults: motor -> (t_us when it ends, lambda to restore). Kept here, in sim
        # time, so a 0.15 s glitch lasts 0.15 s at any --speed, whatever the client's latency.
        self._fault_end: dict[int, tuple[int, float]] = {}
        self._next_fault_end_us = _NEVER
        self._restoring = False
        self._yaw_lost = 0
        self._ftc_motor = 0
        self.params.subscribe(self._on_param)
        for name, i in _LAMBDA.items():
            if self.params[name] != 1.0:
                self._pending_lambda[i] = self.params[name]

    # --- events -------------------------------------------------------------------------
    def subscribe(self, fn: Callable[[Event], None]) -> None:
        self._listeners.append(fn)

    def emit(self, severity: Severity, text: str, kind: str = "", **data) -> None:
        ev = Event(self.t_us, Severity(severity), text, kind, data)
        self.events.append(ev)
        for fn in self._listeners:
            fn(ev)

    def _on_param(self, name: str, value) -> None:
        i = _LAMBDA.get(name)
        if i is not None:
            self._pending_lambda[i] = float(value)
            if not self._restoring and self._fault_end.pop(i, None) is not None:
                self._next_fault_end_us = min((t for t, _ in self._fault_end.values()),
                                              default=_NEVER)

    # --- faults -------------------------------------------------------------------------
    def set_fault(self, motor: int, lam: float, duration_s: float = 0.0) -> str | None:
        """Set motor `motor` (1..4) effectiveness to lam from the next step; with
        duration_s > 0 [s sim] the previous value comes back after that much sim time.
        A later write of SIM_MOTn_LAMBDA for that motor cancels the restore (last write
        wins). Returns None, or the reason the value was refused."""
        name = f"SIM_MOT{motor}_LAMBDA"
        if name not in _LAMBDA:
            return f"no motor {motor}"
        # A glitch during a glitch restores what was there before the first one.
        prev = self._fault_end.get(motor, (0, self.params[name]))[1]
        err = self.params.set(name, lam)
        if err is None and duration_s > 0.0:
            self._fault_end[motor] = (self.t_us + int(round(duration_s * 1e6)), float(prev))
            self._next_fault_end_us = min(t for t, _ in self._fault_end.values())
        return err

    def _end_faults(self) -> None:
        due = [(i, lam) for i, (t, lam) in self._fault_end.items() if t <= self.t_us]
        self._restoring = True
        try:
            for i, lam in due:
                del self._fault_end[i]
                self.params.set(f"SIM_MOT{i}_LAMBDA", lam)
        finally:
            self._restoring = False
        self._next_fault_end_us = min((t for t, _ in self._fault_end.values()), default=_NEVER)

    # --- the tick -----------------------------------------------------------------------
    def tick(self) -> None:
        """One physics step of dt."""
        if self.t_us >= self._next_fault_end_us:
            self._end_faults()
        if self._pending_lambda:
            self._apply_faults()
        self._outer_cnt -= 1
        outer = self._outer_cnt <= 0
        if outer:
            self._outer_cnt = self._outer_div
            self.commander.update(self.state, self.t_us, self.controller.thrust)
        f = self.controller.update(self.state, self.commander.sp, outer)
        self.model.step(f, self.dt)
        self.t_us += self.dt_us
        self.state.refresh(self.t_us)
        if outer:
            self._outer_checks()

    def run_until(self, t_us: int) -> None:
        """Tick until sim time reaches t_us [us]."""
        tick = self.tick
        while self.t_us < t_us:
            tick()

    def _apply_faults(self) -> None:
        for i, lam in sorted(self._pending_lambda.items()):
            if lam != self.model.lam[i - 1]:
                self.model.set_lambda(i, lam)
                text = (f"motor {i} effectiveness cleared" if lam == 1.0
                        else f"motor {i} effectiveness {lam:.2f}")
                self.emit(Severity.WARNING if lam < 1.0 else Severity.INFO, text, "fault",
                          motor=i, lam=lam)
        self._pending_lambda.clear()

    def _outer_checks(self) -> None:
        c, st = self.commander, self.state
        self.battery.step(st.f_actual, self._dt_outer)
        for fs in self.failsafe.step(self.t_us, st, c.armed, c.mode, c.landed_state,
                                     battery_remaining=self.battery.remaining,
                                     touchdown_speed=self.model.take_touchdown_peak(),
                                     last_setpoint_us=c.last_setpoint_us,
                                     home_ned=c.home_ned, last_sticks_us=c.sticks.t_us):
            self.emit(fs.severity, fs.text, fs.event_kind, failsafe=fs.kind)
            apply_failsafe(fs, c)
        ftc = self.controller.ftc_engaged_motor
        if ftc != self._ftc_motor:
            if ftc:
                self.emit(Severity.CRITICAL, f"motor {ftc} lost: spinning, yaw given up",
                          "fault", motor=ftc, ftc=True)
            else:
                self.emit(Severity.INFO, "rotor-loss mode off", "fault", ftc=False)
            self._ftc_motor = ftc
        lost = self.controller.yaw_lost_motor if c.armed else 0
        if lost != self._yaw_lost:
            if lost:
                self.emit(Severity.CRITICAL, f"motor {lost} saturated: yaw authority lost",
                          "fault", motor=lost, yaw_authority=False)
            else:
                self.emit(Severity.INFO, "yaw authority regained", "fault", yaw_authority=True)
            self._yaw_lost = lost
