# A robustness sweep (scripts/dcsteer sweep): every plant drawn from these ranges runs the three truck
# tests of bench_tracking.yaml with ARC II and PID through the ROS-free loop.
# Assumption: the ranges span bench_tracking.yaml's perturbed corner (bulk modulus -40 %, leakage x3,
# mass +50 %, damping x2, pump speed 600 to 2000 rpm) on both sides of the nominal plant.
# Assumption: the piston's seal friction halves to doubles with wear and temperature; the tires' cornering
# stiffness spans -30 % (worn, hot, lightly loaded) to +30 %; the contact patch's twist stiffness, which no
# source gives (fl60_truck.yaml), a decade each way; its friction 0.5 (wet) to 1.4 (dry), from the nominal
# 0.8; the sensors' noise 0.5x to 2x their data sheets'.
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
  piston_friction_factor: {loguniform: [0.5, 2.0]}
  cornering_stiffness_factor: {uniform: [0.7, 1.3]}
  patch_stiffness_factor: {loguniform: [0.1, 10.0]}
  scrub_friction_factor: {uniform: [0.625, 1.75]}
  sensor_noise_factor: {loguniform: [0.5, 2.0]}
