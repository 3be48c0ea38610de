# Fault tolerance in wind (issue 13): motor 1's lambda x steady wind speed x Dryden
# turbulence, fault at t = 15 s in a 10 m hover. The wind is a vehicle parameter of each run
# (SIM_WIND_SPD from the west, SIM_WIND_TURB = W20 of MIL-F-8785C: 7.7 light, 15.4 moderate).
name: wind-x-lambda
base: hover_30s.yaml
sweep:
  motors: [1]
  lambda: [1.0, 0.8, 0.6]
  onset: [15]               # [s sim from the scenario start]
  params:
    SIM_WIND_SPD: [0, 5, 10]        # [m/s]
    SIM_WIND_TURB: [0, 15.4]        # [m/s] W20
    SIM_WIND_DIR: [270]             # [deg] from the west
heatmaps:
  - {x: lambda, y: SIM_WIND_SPD, value: max_alt_err}
  - {x: lambda, y: SIM_WIND_SPD, value: max_pos_err}
  - {x: SIM_WIND_TURB, y: SIM_WIND_SPD, value: max_pos_err}
  - {x: lambda, y: SIM_WIND_SPD, value: outcome_code}
