# The tracking benchmark (dcsteer_bench.bench_tracking): tests, their limits in the test's unit
# (0: not judged), plant perturbation, how the error is split into transient and steady state,
# and the step change of the plant that the adaptation must follow.
# Positions are of the piston, m; the single-rack tests in degrees report the
# error at the rotary output (piston error over the pitch radius).
bench:
  # Assumption: one fixed seed, sensor noise on (the plant's sensors as configured).
  seed: 1
  # Assumption: the first second starts the loop from rest (the handwheel profile
  # starts at full rate, the pump speed reading arrives after 10 ms, eta_1 from 0);
  # errors are taken after it and the start-up's largest error is reported apart.
  startup_s: 1.0
  # Assumption: steady state is where the desired position stayed within 0.05 mm
  # for the last 0.5 s (a settled step, a hold at the stroke, a straight section).
  steady_window_s: 0.5
  steady_tolerance_m: 5.0e-5
  perturbation:
    # Bulk modulus -40 %.
    bulk_modulus_factor: 0.6
    # Pump leakage x3.
    pump_leakage_factor: 3.0
    # Equivalent mass +50 %.
    equivalent_mass_factor: 1.5
    # Viscous damping x2.
    viscous_damping_factor: 2.0
    # Pump speed swept 600 to 2000 rpm during the run (appendix A's idle up).
    engine_speed_start_rpm: 600.0
    engine_speed_end_rpm: 2000.0
    # The corner keeps the piston's friction, the tires, the contact patch and the sensors' noise nominal:
    # the hydraulics are what ARC adapts to; a sweep (sweep_robustness.yaml) draws the rest.
    piston_friction_factor: 1.0
    cornering_stiffness_factor: 1.0
    patch_stiffness_factor: 1.0
    scrub_friction_factor: 1.0
    sensor_noise_factor: 1.0
  # Assumption: nominal runs at 1000 rpm, the speed the PID was tuned at (arc_controller.yaml).
  nominal_engine_speed_rpm: 1000.0
  adaptation:
    # With the pump speed held (the nominal runs' speed), the plant steps to the perturbation's
    # leakage, or to its bulk modulus, at change_s; each of ARC II's estimates is to settle within
    # settle_band of the change it makes (its final value: the mean of the last final_window_s,
    # against the mean of the 0.5 s before the change) within 2 s, and the error to return under
    # the test's limit.
    tests: sine_single_rack,sine_linear,dlc_low_speed
    change_s: 6.0
    duration_s: 16.0
    final_window_s: 1.0
    settle_band: 0.1
tests:
  sine_sim:
    figure: "5.8"
    # Sections 5.4.2-5.4.4: what the dissertation reports.
    dissertation: closely tracks (no number given)
    title: sinusoidal desired position (simulation)
    actuator: single_rack
    kind: sinusoid
    unit: mm
    # Assumption: 1 m/s rolls the tires (no dry-park twist) and keeps the parking
    # ratio flat (speed schedule from 2 m/s), so the setpoint is the handwheel's.
    speed_m_s: 1.0
    # Assumption: +-10 mm at 0.25 Hz, 16 mm/s, inside the 27 mm/s of appendix A.
    amplitude_m: 0.010
    frequency_hz: 0.25
    path_size_m: 0.0
    duration_s: 9.0
    # Assumption: the dissertation gives no number for 5.8; the 1 mm of the lab sinusoid (5.14).
    # A sinusoid never holds: the whole run is judged by the transient limit.
    transient_limit: 1.0
    steady_limit: 0.0
    true_limit: 0.0
    truck_test: false
  square_sim:
    figure: "5.9"
    # Sections 5.4.2-5.4.4: what the dissertation reports.
    dissertation: closely tracks (no number given)
    title: square desired position (simulation)
    actuator: single_rack
    kind: square
    unit: mm
    speed_m_s: 1.0
    # Assumption: +-10 mm steps every 2 s (0.25 Hz).
    amplitude_m: 0.010
    frequency_hz: 0.25
    path_size_m: 0.0
    duration_s: 9.0
    # Assumption: no number for 5.9; a step's transient is not judged, the hold by 5.18's 0.2 mm.
    transient_limit: 0.0
    steady_limit: 0.2
    true_limit: 0.0
    truck_test: false
  sine_single_rack:
    figure: "5.11"
    # Sections 5.4.2-5.4.4: what the dissertation reports.
    dissertation: within 0.5 deg
    title: single-rack lab sinusoid
    actuator: single_rack
    kind: sinusoid
    unit: deg
    speed_m_s: 1.0
    # Assumption: +-15 mm (+-19 deg of output) at 0.25 Hz: 24 mm/s, near appendix A's 27 mm/s.
    amplitude_m: 0.015
    frequency_hz: 0.25
    path_size_m: 0.0
    duration_s: 9.0
    # Figure 5.11: within 0.5 deg (a sinusoid never holds: the transient limit judges it all).
    transient_limit: 0.5
    steady_limit: 0.0
    true_limit: 0.0
    truck_test: false
  square_single_rack:
    figure: "5.12"
    # Sections 5.4.2-5.4.4: what the dissertation reports.
    dissertation: below 0.5 deg
    title: single-rack lab square wave
    actuator: single_rack
    kind: square
    unit: deg
    speed_m_s: 1.0
    amplitude_m: 0.015
    frequency_hz: 0.25
    path_size_m: 0.0
    duration_s: 9.0
    # Figure 5.12: below 0.5 deg once a step has settled (the steps themselves are not judged).
    transient_limit: 0.0
    steady_limit: 0.5
    true_limit: 0.0
    truck_test: false
  sine_linear:
    figure: "5.14"
    # Sections 5.4.2-5.4.4: what the dissertation reports.
    dissertation: within 1 mm
    title: linear-cylinder lab sinusoid
    actuator: linear
    kind: sinusoid
    unit: mm
    speed_m_s: 1.0
    # Assumption: +-30 mm (+-11 deg of road wheel) at 0.25 Hz, 47 mm/s of the 80 mm/s limit.
    amplitude_m: 0.030
    frequency_hz: 0.25
    path_size_m: 0.0
    duration_s: 9.0
    # Figure 5.14: within 1 mm (a sinusoid never holds: the transient limit judges it all).
    transient_limit: 1.0
    steady_limit: 0.0
    true_limit: 0.0
    truck_test: false
  step_linear:
    figure: "5.15"
    # Sections 5.4.2-5.4.4: what the dissertation reports.
    dissertation: below 1 mm at steady state
    title: linear-cylinder lab filtered step
    actuator: linear
    kind: square
    unit: mm
    speed_m_s: 1.0
    # Assumption: +-30 mm steps every 2.5 s, filtered by the driver's hands and the rate limit.
    amplitude_m: 0.030
    frequency_hz: 0.2
    path_size_m: 0.0
    duration_s: 11.0
    # Figure 5.15: below 1 mm at steady state.
    transient_limit: 0.0
    steady_limit: 1.0
    true_limit: 0.0
    truck_test: false
  dlc_low_speed:
    figure: "5.17"
    # Sections 5.4.2-5.4.4: what the dissertation reports.
    dissertation: well below 1 mm
    title: low-speed double lane change (truck)
    actuator: linear
    kind: double_lane_change
    unit: mm
    # Assumption: 5 m/s (18 km/h), a low-speed lane change.
    speed_m_s: 5.0
    amplitude_m: 0.0
    frequency_hz: 0.0
    # ISO 3888-1: lane offset 3.5 m.
    path_size_m: 3.5
    # The 95 m of the layout at 5 m/s and the straight after it.
    duration_s: 26.0
    # Figure 5.17, as the targets put it: below 0.5 mm transient and 0.1 mm steady.
    transient_limit: 0.5
    steady_limit: 0.1
    true_limit: 0.0
    truck_test: true
  dry_park:
    figure: "5.18"
    # Sections 5.4.2-5.4.4: what the dissertation reports.
    dissertation: below 1 mm transient, below 0.2 mm steady state
    title: dry park, standstill lock to lock (truck)
    actuator: linear
    kind: dry_park
    unit: mm
    speed_m_s: 0.0
    # Assumption: a request of 140 mm, beyond the 115 mm limit, so the setpoint holds
    # at lock for part of each cycle (steady state against the full scrub moment).
    amplitude_m: 0.140
    # Assumption: lock to lock and back in 10 s: 56 mm/s of the 80 mm/s limit.
    frequency_hz: 0.1
    path_size_m: 0.0
    duration_s: 16.0
    # Figure 5.18: below 1 mm transient, 0.2 mm steady; the true error below 1.5 mm (the sensor's
    # linearity on top).
    transient_limit: 1.0
    steady_limit: 0.2
    true_limit: 1.5
    truck_test: true
  lane_change_25:
    figure: "-"
    # The dissertation has no highway run.
    dissertation: not tested
    title: 25 m/s lane change (truck)
    actuator: linear
    kind: double_lane_change
    unit: mm
    speed_m_s: 25.0
    amplitude_m: 0.0
    frequency_hz: 0.0
    path_size_m: 3.5
    # The 95 m layout at 25 m/s and the straight after it.
    duration_s: 10.0
    # As the low-speed lane change; the 10 s run ends before the setpoint holds (no steady state).
    transient_limit: 0.5
    steady_limit: 0.0
    true_limit: 0.0
    truck_test: true
