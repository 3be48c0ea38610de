"""Missions in three modules, each rule in one of them:

- `store`: the stored mission and its validation (which items and frames can be flown).
- `executor`: its execution in AUTO.MISSION (`MissionProgress`, the one owner of the
  current item, the mission state and the speed override; `MissionTask`).
- the MAVLink mission protocol is `sitl.mavlink.mission_proto` (encoding and the exchange).
"""
