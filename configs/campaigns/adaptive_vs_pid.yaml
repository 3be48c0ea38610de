# The paper's adaptive altitude law against the PX4 cascade, as lambda_1 drops: the
# parameter axis sets CTL_ALT_MODE at boot (0 PX4 cascade, 1 adaptive backstepping).
name: adaptive-vs-pid
base: hover_30s.yaml
sweep:
  motors: [1]
  lambda: [1.0, 0.9, 0.8, 0.7, 0.6, 0.5]
  onset: [15]
  params: {CTL_ALT_MODE: [0, 1]}
heatmaps:
  - {x: lambda, y: CTL_ALT_MODE, value: max_alt_err}
  - {x: lambda, y: CTL_ALT_MODE, value: t_recover}
  - {x: lambda, y: CTL_ALT_MODE, value: outcome_code}
recover_threshold: 0.05     # [m]
