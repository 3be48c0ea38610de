# Reposition (DO_REPOSITION, lat/lon computed from local n/e) then Return-To-Launch.
name: rtl-after-goto
description: Take off, go to 30 m north / 20 m east at 15 m facing east, then RTL home.
timeout: 200
timeline:
  - arm: true
  - takeoff: 10
  - wait: {event: takeoff_complete, timeout: 30}
  - goto: {n: 30, e: 20, alt: 15, yaw: 90}
  - wait: {event: {arrived: 1.5}, timeout: 60}
  - after: 2
    label: at_goto
  - rtl: true
  - wait: {event: landed, timeout: 120}
expect:
  heading: {target: 90, tol: 10, at: at_goto}
  lands_within: 1.0
  max_tilt: 45                   # [deg] (PX4 MPC_TILTMAX_AIR default)
  no_crash: true
