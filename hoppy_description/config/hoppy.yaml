# HOPPY parameters that are not rigid-body data (masses, lengths and inertias live in
# ../urdf/hoppy.urdf). Source: ../shared/HOPPY_MODEL.md sections 2-5 and the HOPPY paper.
# Every number of the project that is not rigid-body data is typed here exactly once; the
# crate parses this file into typed structs (src/params.rs), whose field docs give the units.
# Derived values (gear ratio, encoder counts per joint revolution, back-EMF damping, polygon
# rows, ...) are computed by methods, never typed.

environment:
  gravity: 9.81                 # m/s^2, acts along -z

# One motor type drives both actuated joints (brushed DC, voltage driven, inductance neglected).
motor:
  torque_constant: 0.0135       # kT, N m / A
  back_emf_constant: 0.0186     # kv, V s / rad (at the motor shaft)
  winding_resistance: 1.3       # Rw, ohm
  rotor_inertia: 7.0e-6         # I_rotor, kg m^2 (at the motor shaft)
  encoder_counts_per_rev: 28.0  # quadrature counts per motor revolution

# Pololu VNH5019 on a 12 V supply.
driver:
  supply_voltage: 12.0          # Vmax, V
  current_limit: 30.0           # A (paper)

# Gear trains and the original simulator's feasible (torque, speed) polygons,
#   |tau| <= torque_bound,  |tau + back_emf_slope * w| <= back_emf_bound   (w: joint speed).
actuators:
  hip:
    joint: hip_joint
    gearbox_ratio: 26.9
    belt_ratio: 1.0
    polygon:
      torque_bound: 4.3578      # N m
      back_emf_slope: 0.1391    # N m s / rad
      back_emf_bound: 3.3356    # N m
    encoder:
      zero_offset_counts: 0     # counts at q = 0
      direction: 1              # +1 or -1: sign of counts per positive joint angle
  knee:
    joint: knee_joint
    gearbox_ratio: 19.2
    belt_ratio: 1.5
    polygon:
      torque_bound: 4.6656
      back_emf_slope: 0.1594
      back_emf_bound: 3.5712
    encoder:
      zero_offset_counts: 0
      direction: 1

# Knee spring: `count` identical springs in parallel, each tau = slope * q + offset.
spring:
  joint: knee_joint
  count: 2
  slope: -0.0242                # N m / rad, per spring
  offset: 0.0108                # N m, per spring

contact:
  ground_height: 0.0            # m, flat ground
  liftoff_force: 1.5            # N, stance ends when the contact force z falls below this

# Joint-speed estimate lambda s / (s + lambda) of the hardware controller, used by the driver,
# the simulator's sensors and the controller alike. The paper's lambda is ~10 rad/s; we use 60:
# at 10 the estimate lags ~100 ms, longer than a stance (~90 ms), and our hopping controller
# without gantry encoders stops hopping (measured: hoppy_cli/tests/hardware_loop.rs fails at 10).
speed_filter:
  cutoff: 60.0                  # lambda, rad/s
  sample_period: 0.001          # T, s (1 kHz control)
