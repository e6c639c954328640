# A robustness sweep (scripts/dcsteer sweep): every plant drawn from these ranges runs the three truck
# tests of bench_tracking.yaml with ARC II and PID through the ROS-free loop.
# Assumption: the ranges span bench_tracking.yaml's perturbed corner (bulk modulus -40 %, leakage x3,
# mass +50 %, damping x2, pump speed 600 to 2000 rpm) on both sides of the nominal plant.
seed: 1
plants: 100
tests: [dlc_low_speed, dry_park, lane_change_25]
laws: [arc2, pid]
parameters:
  bulk_modulus_factor: {uniform: [0.6, 1.4]}
  pump_leakage_factor: {loguniform: [0.33, 3.0]}
  equivalent_mass_factor: {uniform: [0.67, 1.5]}
  viscous_damping_factor: {loguniform: [0.5, 2.0]}
  engine_speed_start_rpm: {uniform: [600.0, 2000.0]}
  engine_speed_end_rpm: {uniform: [600.0, 2000.0]}
