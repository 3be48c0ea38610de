# A collective fault (every motor at the same lambda) in a 10 m hover: the paper's
# adaptive altitude law (CTL_ALT_MODE 1) against the PX4 cascade (0) (issue 14; the
# in-process tables are in docs/diagnosis.md).
name: collective-alt-mode
base: hover_30s.yaml
sweep:
  motors: [[1, 2, 3, 4]]
  lambda: [1.0, 0.75, 0.6]
  onset: [15]
  params: {CTL_ALT_MODE: [0, 1]}
heatmaps:
  - {x: lambda, y: CTL_ALT_MODE, value: max_alt_err}
  - {x: lambda, y: CTL_ALT_MODE, value: t_recover}
recover_threshold: 0.05     # [m]
