# Swash-plate controller: beta command to proportional-valve voltage, and the
# charge pump speed (dcsteer_control.swash_plate_control). Limits (beta_max, the
# valve's -10..10 V, input timeout) come from dcsteer_common's limits file.
swash_plate_controller:
  ros__parameters:
    # Loop crossover (63 % of a step in 8 ms; the closed-loop -3 dB is about
    # 200 rad/s, 32 Hz). Assumption: 20 Hz, 3x the ARC's position loop (40 1/s, see
    # arc_controller.yaml) so the outer loop sees a near-ideal pump, and
    # 5x below the valve (100 Hz, section 7.1.6) so the valve is a unit gain
    # at crossover; the constructor refuses more than a quarter of omega_sv.
    bandwidth_rad_s: 125.0
    # Assumption: integral zero a decade below crossover (1/T_i = 12.5 rad/s):
    # removes a constant swash-plate moment with little overshoot.
    integral_time_s: 0.08
    # Assumption: the deadband inverse ramps in over 0.5 % of beta error, about
    # twice the resolution of the swash-plate potentiometer (section 7.1.6).
    deadband_blend_beta: 0.005
    valve:
      # Appendix A.1.3: a valve rated 20 L/min at 35 bar per metering edge,
      # i.e. 3.33e-4 m^3/s at 10 V. (Table 7.4's 40 L/min valve at the assumed
      # ~9 bar per edge the charge pressure leaves gives about the same.)
      flow_gain_m3_s_v: 3.333e-5
      # Section 7.1.6: "over 100 Hz bandwidth"; 2 pi 100 rad/s.
      natural_frequency_rad_s: 628.0
      # Assumption: a well-damped proportional valve (actuating time < 10 ms
      # for a 0-100 % step, Table 7.4).
      damping_ratio: 0.7
      # Assumption: 5 % spool overlap, typical of a proportional (not servo) valve.
      deadband_v: 0.5
    control_cylinder:
      # Appendix A.2.1: D_DC = 0.022 m.
      bore_m: 0.022
      # Appendix A.2.1: H_DC = 0.054 m for -100 % to +100 %.
      stroke_m: 0.054
    charge_pump:
      # Appendix A.2.1: a 2 cm^3/rev gear pump on a variable-speed motor.
      displacement_m3_rev: 2.0e-6
      # Appendix A.2.1: eta_vol = 90 %.
      volumetric_efficiency: 0.9
      # Appendix A.2.1: -100 % to +100 % in 0.150 s (8.21 L/min, 4562 rpm).
      full_swing_time_s: 0.150
