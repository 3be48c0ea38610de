# A 20 m square at 10 m, uploaded as local north/east waypoints, then land at home.
name: square-mission
description: Take off to 10 m, fly a 20 m square mission, land back at home.
timeout: 200          # [s sim]
timeline:
  - arm: true
  - takeoff: 10       # [m] above home
  - wait: {event: takeoff_complete, timeout: 30}
  - mission:
      frame: local    # [n, e, alt] in metres from home
      acceptance_radius: 1.0
      waypoints:
        - [20, 0, 10]
        - [20, 20, 10]
        - [0, 20, 10]
        - [0, 0, 10]
  - start_mission: true
  - wait: {event: mission_complete, timeout: 120}
  - land: true
  - wait: {event: landed, timeout: 60}
expect:
  mission_complete_within: 40   # [s] from mission start (4 legs of 20 m)
  waypoints_reached: 1.0        # [m] closest approach to every waypoint (= acceptance radius)
  lands_within: 1.5             # [m] from home (the last waypoint is home, radius 1 m)
  max_tilt: 45                  # [deg] (PX4 MPC_TILTMAX_AIR default)
  no_crash: true
