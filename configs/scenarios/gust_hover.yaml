# A discrete 1-cos gust (MIL-F-8785C) in a 10 m hover, started in flight by the `gust`
# action (SIM_WIND_G_DIR / _RISE / _HOLD, then SIM_WIND_G_SPD): the vehicle is pushed and
# comes back, without a crash.
name: gust-hover
description: 10 m hover, a 6 m/s 1-cos gust from the east (1.5 s rise, 2 s hold).
timeout: 90
telemetry_hz: 10
timeline:
  - arm: true
  - takeoff: 10
  - wait: {event: takeoff_complete, timeout: 30}
  - after: 2
    gust: {speed: 6, direction: 90, rise: 1.5, hold: 2}
  - after: 10
    land: true
  - wait: {event: landed, timeout: 40}
expect:
  no_crash: true
