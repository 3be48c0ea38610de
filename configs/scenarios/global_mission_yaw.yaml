# A mission given as lat/lon (around the default home 47.397742, 8.545594), a yaw, RTL.
name: global-mission-yaw
description: Two lat/lon waypoints, then yaw to 180 deg in Hold, then RTL.
timeout: 200
timeline:
  - arm: true
  - takeoff: 8
  - wait: {event: takeoff_complete, timeout: 30}
  - mission:
      frame: global
      waypoints:
        - {lat: 47.397922, lon: 8.545594, alt: 8}   # ~20 m north of home
        - {lat: 47.397922, lon: 8.545860, alt: 8}   # ~20 m north, ~20 m east
  - start_mission: true
  - wait: {event: mission_complete, timeout: 90}
  - hold: true
  - yaw: 180
  - after: 6
    label: yawed
  - rtl: true
  - wait: {event: landed, timeout: 120}
expect:
  waypoints_reached: 1.0
  heading: {target: 180, tol: 10, at: yawed}
  lands_within: 1.0
  no_crash: true
