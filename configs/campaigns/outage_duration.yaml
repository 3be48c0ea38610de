# How long a total loss of one motor can last before the 10 m hover is lost: motor 1 at
# lambda 0 (and 0.3) for 0.05 .. 0.6 s at t = 15 s, restored by the vehicle itself in sim
# time (INJECT_FAILURE param5), so every duration is exact at any --speed.
name: outage-duration
base: hover_30s.yaml
sweep:
  motors: [1]
  lambda: [0.0, 0.3]
  onset: [15]
  duration: [0.05, 0.1, 0.2, 0.3, 0.45, 0.6]   # [s sim]
heatmaps:
  - {x: duration, y: lambda, value: max_alt_err}
  - {x: duration, y: lambda, value: max_tilt}
  - {x: duration, y: lambda, value: outcome_code}
recover_threshold: 0.1      # [m]
