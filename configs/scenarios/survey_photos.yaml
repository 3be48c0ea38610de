# A QGroundControl survey plan (configs/plans/survey.plan, made by tools/make_survey_plan.py):
# a 100 m x 60 m lawnmower at 5 m/s, 20 m up, a photo every 10 m (DO_SET_CAM_TRIGG_DIST).
name: survey-photos
description: Fly the QGC survey plan from the ground; 44 photos 10 m apart, then RTL.
timeout: 300          # [s sim]
timeline:
  - mission: {plan: ../plans/survey.plan}   # mission items (and any fence / rally points)
  - arm: true
  - start_mission: true
  - wait: {event: mission_complete, timeout: 250}
  - wait: {event: landed, timeout: 60}
expect:
  photos: {count: 44, spacing: 10, tol: 1.0}   # 4 transects x 11 photos, 10 m +- 1 m apart
  waypoints_reached: 2.1      # [m] every survey waypoint (NAV_ACC_RAD 2 m)
  lands_within: 1.5           # [m] from home (the plan ends with RTL)
  no_crash: true
