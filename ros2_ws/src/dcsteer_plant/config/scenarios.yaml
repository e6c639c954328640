# Scenarios of `scripts/dcsteer sim`: what each sets on the plant (sim.* parameters).
# speed and duration can be changed with --speed and --duration.
# Assumption: FL60 body width 96 in (2.44 m); sets the ISO 3888-1 lane widths in the report.
vehicle_width_m: 2.44
# Assumption: a US interstate's 12 ft lanes and 10 ft shoulder; pull_over ends on the shoulder's
# centre line (its path_size_m: half of each) and bench failsafe judges where it stands by them.
lane_width_m: 3.66
shoulder_width_m: 3.05
scenarios:
  double_lane_change:
    description: ISO 3888-1 double lane change, closed loop (pure pursuit driver)
    kind: double_lane_change
    speed_m_s: 20.0
    duration_s: 10.0
    # ISO 3888-1: lane offset 3.5 m
    path_size_m: 3.5
    engine_speed_rpm: 1400.0
    amplitude_rad: 0.0
    frequency_hz: 0.0
  figure8:
    description: figure 8 of two loops, closed loop, at moderate speed
    kind: figure_eight
    speed_m_s: 8.0
    duration_s: 40.0
    # Assumption: 25 m loops, well above the FL60's ~8 m turning radius.
    path_size_m: 25.0
    engine_speed_rpm: 1000.0
    amplitude_rad: 0.0
    frequency_hz: 0.0
  lane_keep:
    description: lane keeping on a straight road, closed loop (chapter 6's fallbacks keep the lane)
    kind: lane_keep
    speed_m_s: 25.0
    duration_s: 20.0
    path_size_m: 0.0
    engine_speed_rpm: 1400.0
    amplitude_rad: 0.0
    frequency_hz: 0.0
  lane_keep_curve:
    description: lane keeping into a curve, 100 m straight then a 250 m radius to the left, closed loop
    kind: lane_keep
    speed_m_s: 25.0
    duration_s: 20.0
    # Assumption: 250 m, a highway curve the FL60 takes at 25 m/s (0.26 g).
    path_size_m: 250.0
    engine_speed_rpm: 1400.0
    amplitude_rad: 0.0
    frequency_hz: 0.0
  pull_over:
    description: pulling over from lane keeping onto the right shoulder and braking to a stand there, closed loop
    kind: pull_over
    speed_m_s: 25.0
    duration_s: 25.0
    # The shoulder's centre line, half a lane and half a shoulder (above) right of the lane's.
    path_size_m: 3.355
    engine_speed_rpm: 1400.0
    amplitude_rad: 0.0
    frequency_hz: 0.0
  sinusoid:
    description: open-loop sinusoidal handwheel (figures 5.8, 5.11, 5.14)
    kind: sinusoid
    speed_m_s: 5.0
    duration_s: 10.0
    path_size_m: 0.0
    engine_speed_rpm: 1000.0
    # one handwheel turn at 0.5 Hz
    amplitude_rad: 6.28
    frequency_hz: 0.5
  square:
    description: open-loop square handwheel steps (figures 5.9, 5.12, 5.15)
    kind: square
    speed_m_s: 5.0
    duration_s: 10.0
    path_size_m: 0.0
    engine_speed_rpm: 1000.0
    amplitude_rad: 3.14
    frequency_hz: 0.25
  dry_park:
    description: standstill steering, lock to lock (figure 5.18), the worst load
    kind: dry_park
    speed_m_s: 0.0
    duration_s: 12.0
    path_size_m: 0.0
    engine_speed_rpm: 600.0
    amplitude_rad: 12.0
    frequency_hz: 0.1
