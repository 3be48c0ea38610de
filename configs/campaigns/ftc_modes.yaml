# Fault-tolerance modes against every single-motor fault, in hover and in forward flight
# (issue 14): motor x lambda x CTL_FTC_MODE (0 PX4 cascade, 1 rotor-loss law with perfect
# detection, 2 rotor-loss law with the rate-residual detector, 3 allocation with the
# online estimate lam_hat and the rotor-loss law on its verdict) x onset (15 s: hover at
# 10 m; 30 s: forward flight at 5 m/s). 224 runs; tools/ftc_campaign.py flies the same
# grid in-process (no sockets) and adds the estimator's time to detection; the tables
# are in docs/diagnosis.md.
name: ftc-modes
base: ftc_forward_base.yaml
sweep:
  motors: [1, 2, 3, 4]
  lambda: [1.0, 0.8, 0.6, 0.5, 0.4, 0.2, 0.0]
  onset: [15, 30]            # [s sim]: 15 in hover, 30 in forward flight at 5 m/s
  params: {CTL_FTC_MODE: [0, 1, 2, 3]}
heatmaps:
  - {x: lambda, y: CTL_FTC_MODE, value: outcome_code}
  - {x: lambda, y: CTL_FTC_MODE, value: max_alt_err}
  - {x: lambda, y: motors, value: outcome_code}
recover_threshold: 0.1       # [m]
