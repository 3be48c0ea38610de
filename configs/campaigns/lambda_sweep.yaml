# Every single motor x lambda from healthy (1.0) to lost (0.0), fault at t = 15 s in a 10 m hover.
name: lambda-sweep
base: hover_30s.yaml
sweep:
  motors: [1, 2, 3, 4]
  lambda: [1.0, 0.8, 0.6, 0.4, 0.2, 0.0]
  onset: [15]               # [s sim from the scenario start]
heatmaps:
  - {x: lambda, y: motors, value: max_alt_err}
  - {x: lambda, y: motors, value: outcome_code}
  - {x: lambda, y: motors, value: t_recover}
recover_threshold: 0.05     # [m]: errors here are decimetres; 0.5 m would read 0 s
