"""The simulated camera: it takes a photo on a single capture, on a time interval
(IMAGE_START_CAPTURE with an interval, DO_SET_CAM_TRIGG_INTERVAL) or every D metres
flown (DO_SET_CAM_TRIGG_DIST, PX4's camera_trigger distance mode), and records video
on/off. Each photo is a `Photo`: the geotag is the ground truth at the shutter instant
(the outer-loop step the trigger fires on), so it matches the truth log exactly.

Distance mode counts horizontal distance flown (local NED, as PX4's camera_trigger does)
and fires at each multiple of D on that odometer, so spacing errors never accumulate;
``now`` (param3 = 1) fires one photo at once and starts the count there.
"""
from __future__ import annotations

import math
from typing import NamedTuple


class Photo(NamedTuple):
    """One photo: image ``index`` (0, 1, ...), sim time t_us [us], the geotag (lat/lon
    [deg], alt_amsl [m], alt_rel [m] above home, pos_ned [m] local NED), the camera's
    orientation q_ned (w, x, y, z; vehicle heading plus the gimbal's pitch and yaw, level)
    and what fired it ("single", "interval", "distance")."""
    index: int
    t_us: int
    lat_deg: float
    lon_deg: float
    alt_amsl: float
    alt_rel: float
    pos_ned: tuple[float, float, float]
    q_ned: tuple[float, float, float, float]
    trigger: str


class CameraStatus(NamedTuple):
    """What CAMERA_CAPTURE_STATUS / CAMERA_SETTINGS report."""
    image_count: int
    interval_s: float       # [s] 0 when no interval capture runs
    distance_m: float       # [m] 0 when distance triggering is off
    video: bool
    video_t0_us: int        # [us] when video recording started
    mode: int               # CAMERA_MODE (0 image, 1 video, 2 survey)
    zoom: float             # [%] 0..100
    focus: float            # [%] 0..100


class Camera:
    def __init__(self, params) -> None:
        self.params = params
        self.count = 0              # photos taken (the next image index)
        self.last_shot_us = -(1 << 62)
        self.dist = 0.0             # [m] distance trigger (0 off)
        self.odo = 0.0              # [m] horizontal distance flown since it was set
        self.next_odo = 0.0         # [m]
        self.last_ne: tuple[float, float] | None = None
        self.interval_us = 0        # interval trigger (0 off)
        self.next_us = 0
        self.remaining = 0          # photos left in an interval capture (0: unlimited)
        self.pending_single = 0     # single photos asked for, taken on the next step
        self.video = False
        self.video_t0_us = 0
        self.mode, self.zoom, self.focus = 0, 0.0, 0.0

    # --- requests ---------------------------------------------------------------------
    def single(self) -> None:
        self.pending_single += 1

    def start_interval(self, t_us: int, interval_s: float, count: int = 0) -> None:
        """A photo now, then every interval_s [s] (count photos in all; 0 unlimited)."""
        if interval_s <= 0.0:
            self.stop_interval()
            if count >= 1:
                self.pending_single += 1
            return
        self.interval_us = max(1, int(round(interval_s * 1e6)))
        self.next_us = -1          # the first photo on the next step, the rest from there
        self.remaining = max(0, int(count))

    def stop_interval(self) -> None:
        self.interval_us = 0
        self.remaining = 0

    def set_distance(self, dist_m: float, now: bool) -> None:
        """Every dist_m [m] flown (0 off); now: a photo at once, counting from here."""
        self.dist = max(0.0, dist_m)
        self.odo = 0.0
        self.next_odo = 0.0 if now else self.dist
        self.last_ne = None

    def set_video(self, on: bool, t_us: int) -> None:
        if on and not self.video:
            self.video_t0_us = t_us
        self.video = on

    def status(self, t_us: int) -> CameraStatus:
        return CameraStatus(self.count, self.interval_us * 1e-6, self.dist, self.video,
                            self.video_t0_us, self.mode, self.zoom, self.focus)

    # --- the outer-loop step ------------------------------------------------------------
    def step(self, t_us: int, pos_ned) -> list[str]:
        """The triggers due at t_us [us] with the vehicle at pos_ned [m]: a list of
        trigger kinds, one per photo to take now (usually empty)."""
        out: list[str] = []
        if self.pending_single:
            out.extend(["single"] * self.pending_single)
            self.pending_single = 0
        if self.interval_us and t_us >= self.next_us:
            out.append("interval")
            self.next_us = (t_us if self.next_us < 0 else self.next_us) + self.interval_us
            if self.next_us <= t_us:
                self.next_us = t_us + self.interval_us
            if self.remaining:
                self.remaining -= 1
                if self.remaining == 0:
                    self.interval_us = 0
        if self.dist > 0.0:
            n, e = pos_ned[0], pos_ned[1]
            if self.last_ne is not None:
                self.odo += math.hypot(n - self.last_ne[0], e - self.last_ne[1])
            self.last_ne = (n, e)
            if self.odo >= self.next_odo:
                out.append("distance")
                self.next_odo += self.dist
                if self.next_odo <= self.odo:     # a jump: count from here
                    self.next_odo = self.odo + self.dist
        min_us = int(self.params["SIM_CAM_MIN_INT"] * 1e6)
        if out and t_us - self.last_shot_us < min_us and out[0] != "single":
            return []          # too soon after the last photo (a trigger is skipped)
        return out[:1] if len(out) > 1 and "single" not in out else out

    def shot(self, t_us: int) -> int:
        """Record one photo taken at t_us; returns its image index."""
        i = self.count
        self.count += 1
        self.last_shot_us = t_us
        return i
