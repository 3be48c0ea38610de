# Default vehicle: the paper's Table 1 ("Study on Motion Mathematical Model of Four Rotor
# UAV") plus documented defaults for what the paper leaves open. Every key carries its unit.
# Frames: inertial N-W-Up, body F-L-U (see sitl/paramdefs/model.py); motor i = output i.

physics:
  model: full            # [-] full (Fossen form, eq. 46) | simplified (eq. 52)
  rate_hz: 250           # [Hz] fixed-step integration rate (PX4 SITL's 4 ms step)
  integrator: rk2        # [-] rk2 (midpoint rule) | rk4 (docs/integrator.md)

vehicle:
  mass: 0.5              # [kg] m (Table 1)
  arm_length: 0.255      # [m] l, body origin to each motor (Table 1)
  ixx: 5.9e-3            # [kg m^2] about the CG (Table 1)
  iyy: 5.9e-3            # [kg m^2] about the CG (Table 1)
  izz: 1.16e-3           # [kg m^2] about the CG (Table 1, kept as printed)
  ixy: 0.0               # [kg m^2] product of inertia (eq. 13 sign convention)
  ixz: 0.0               # [kg m^2] product of inertia
  iyz: 0.0               # [kg m^2] product of inertia
  d: 2.4e-3              # [m] yaw torque / thrust of a rotor (Table 1); = C_Q r / C_T
  g: 9.81                # [m/s^2] gravity (Table 1)
  k_t: 0.1               # [N s/m] linear translational drag, force -k_t v_B
  k_r: 1.0e-3            # [N m s/rad] linear rotational drag, moment -k_r omega_B
  cg_x: 0.0              # [m] centre of gravity offset r_g, forward (F-L-U)
  cg_y: 0.0              # [m] r_g, left
  cg_z: 0.0              # [m] r_g, up

motor:
  model: rotor           # [-] rotor (speed lag, eq. 39/43) | direct (thrust as commanded)
  f_max: 2.4525          # [N] per motor: thrust-to-weight 2 (2 m g / 4)
  time_constant: 0.02    # [s] first-order lag of rotor speed behind its command
  c_t: 0.0125            # [1] thrust coefficient C_T (eq. 39); hover at ~505 rad/s
  c_q: 3.0e-4            # [1] drag-torque coefficient C_Q (eq. 43); C_Q r / C_T = d
  radius: 0.1            # [m] rotor radius r (8-inch propeller)
  disc_area: 0.031415926535897934  # [m^2] rotor disc area A = pi r^2
  air_density: 1.225     # [kg/m^3] rho, ISA sea level

home:
  home_lat: 47.397742    # [deg] WGS-84 latitude of the local NED origin
  home_lon: 8.545594     # [deg] WGS-84 longitude
  home_alt: 488.0        # [m] altitude AMSL of the ground at home
