# Base scenario of the shipped campaigns: a 30 s (sim) flight, hover at 10 m; the campaign
# adds `{at: onset, lambda: {motor: value}}` to the schedule of every run.
name: hover-30s
description: Take off to 10 m and hover until t = 30 s (sim); the fault comes from the sweep.
timeout: 60
telemetry_hz: 10            # [Hz] judging uses the truth CSV; telemetry drives the waits (and
                            # the onset: a scheduled step fires on the first message past it)
timeline:
  - arm: true
  - takeoff: 10
  - wait: {event: takeoff_complete, timeout: 25}
  - at: 30                  # [s sim from the scenario start]: end of the run
expect:
  no_crash: true
  alt_error_after_fault: 1.5
