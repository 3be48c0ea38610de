# Two motors faulted together (adjacent and diagonal pairs), two onset times.
name: pair-sweep
base: hover_30s.yaml
sweep:
  motors: [[1, 2], [1, 3], [1, 4], [3, 4]]
  lambda: [1.0, 0.9, 0.8, 0.7]
  onset: [12, 18]
heatmaps:
  - {x: lambda, y: motors, value: max_alt_err}
  - {x: onset, y: motors, value: max_pos_err}
