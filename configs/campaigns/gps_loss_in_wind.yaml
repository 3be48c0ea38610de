# GPS loss in wind (issue 13): the base scenario hovers at 20 m and loses its GPS at
# t = 25 s (PX4: dead reckoning, then descend and land); swept over the steady wind and the
# Dryden turbulence. lambda 1.0: no motor fault, the runs differ only in the air.
name: gps-loss-in-wind
base: ../scenarios/gps_loss_hover_20m.yaml
sweep:
  motors: [1]
  lambda: [1.0]
  onset: [24]
  params:
    SIM_WIND_SPD: [0, 5, 10]       # [m/s]
    SIM_WIND_TURB: [0, 7.7]        # [m/s] W20
heatmaps:
  - {x: SIM_WIND_TURB, y: SIM_WIND_SPD, value: touchdown_speed}
  - {x: SIM_WIND_TURB, y: SIM_WIND_SPD, value: outcome_code}
