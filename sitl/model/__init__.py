"""The flight-dynamics model of the paper "Study on Motion Mathematical Model of Four Rotor
UAV", with the corrections of MODEL.md. numpy and the standard library only; no I/O.

- `physics.Quadrotor`: full Newton-Euler model (eq. 46, Fossen form with CG offset and
  full inertia), rotor lag (eq. 39/43) or direct thrust, Lambda faults, ground clamp, RK4 or RK2;
  `simplified.SimplifiedQuadrotor`: the paper's eq. 52 behind the same API.
  ``plant.plant_from_config(cfg)`` picks one by ``physics.model``.
- `frames`: the only conversion N-W-Up/F-L-U <-> NED/FRD and local NED <-> WGS-84.
- `mixer.Mixer`: u = B f and f = B^-1 u (eq. 53/54).
- `batch.QuadrotorBatch`: many vehicles at once over numpy arrays.
- `airframe`: constants and the one motor table (geometry of the mixer and the physics);
  `dynamics`: each model's equations, written once as source text, and the reference
  derivative compiled from it; `rk4`: the fused RK4 and RK2 steps generated from the same text.

Motor numbering, one everywhere: motor i = lambda_i = output channel i (SERVO_OUTPUT_RAW
servo<i>, ACTUATOR_OUTPUT_STATUS actuator[i-1]) = MAV_CMD_INJECT_FAILURE instance i.
"+" frame: M1 front (CW), M2 right (CCW), M3 rear (CW), M4 left (CCW).
"""
