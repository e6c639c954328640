# Steering position controller (dcsteer_control.steering): ARC II (default),
# ARC I or the PID baseline. beta_max, stroke, piston rate and input timeout
# come from dcsteer_common's limits file.
steering_controller:
  ros__parameters:
    # Section 5.4: ARC II, the position controller used on the truck.
    controller: arc2
    actuator:
      # Table 7.3 / appendix A: the 18 cm^3/rev Parker P1 pump.
      pump_displacement_m3_rev: 18.0e-6
      # Appendix A.2.1: pi (1.626 in)^2 = 5.3587e-3 m^2.
      piston_area_a_m2: 5.3587e-3
      # Assumption: the single-rack cylinder has no rod in either chamber, so
      # A_B = A_A (appendix A sizes with one piston area).
      area_ratio: 1.0
      # Assumption: half the 600 rpm idle of appendix A; slower, the engine is
      # stalling and gamma is too small to steer with.
      pump_speed_min_rpm: 300.0
    arc2:
      # Tuned on the batch loop (dcsteer_bench.bench_tracking): the single rack's
      # position comes from the Pitman-arm tilt sensor, whose output filter settles
      # in 0.1 s (table 7.2), a lag of 43 ms; at the linear cylinder's 39.6 1/s the
      # loop keeps 13 deg of phase and limit-cycles (7.9 deg on the sinusoid).
      # k_1 = 15 1/s with the robust term's 2 1/s is a z_1 loop gain of 17 1/s,
      # phase margin about 45 deg with that lag and the swash-plate loop's.
      gain_k1_1_s: 15.0
      # eps_1 = 2.9e-4 m^2/s keeps h^2/(4 eps_1) = 2 1/s with h = 0.024 + 2.8 x
      # 0.0072 + 0.004 = 0.048 m/s (Arc2Parameters.uncertainty_bound_m_s); the
      # guaranteed ball sqrt(eps_1/k_1) is 4.4 mm (eq. 5.77), the worst case of
      # bounds that are mostly not used at once.
      epsilon_1_m2_s: 2.9e-4
      # Assumption: |d~| <= 4 mm/s, a third of the eta_1 range: the variation
      # of the losses with pressure around their mean.
      disturbance_bound_m_s: 0.004
      # Gamma = 30 1/s^2 < K^2/4 = 72 1/s^2 keeps the (z_1, eta~) dynamics
      # z'' + K z' + Gamma z = 0 overdamped, poles -2 and -15 1/s, so a step
      # after saturation does not overshoot (tests/dcsteer_control/test_arc2.py;
      # 60 1/s^2 overshot 0.2 mm); the slow pole settles eta_1 within 10 % in 1.2 s.
      adaptation_rate_1_s2: 30.0
      # Assumption: pump losses of 10 % of full flow at 600 rpm (eta_vol = 0.9,
      # appendix A) times 3 for wear, 5.4e-5 m^3/s / A_A = 10 mm/s; bounds 12 mm/s.
      eta_1_min_m_s: -0.012
      eta_1_max_m_s: 0.012
      # Assumption: no loss known in advance.
      eta_1_initial_m_s: 0.0
      # The leakage regressor phi_2 = -(p_B - p_A) / Delta p_ref (arc2.py): eta_2
      # is the piston speed the pump's leakage costs at 10 MPa.
      pressure_reference_pa: 1.0e7
      # Assumption: |p_B - p_A| stays below the P1's 280 bar rating (table 7.3;
      # the relief valve is set below it).
      pressure_bound_pa: 2.8e7
      # Gamma_2 = 10 1/s^2: at the 18 MPa of a reversal Gamma_2 phi_2^2 = 32 1/s^2,
      # with Gamma_1 62 < K^2/4 = 72 1/s^2, so the (z_1, eta~) dynamics stay
      # overdamped, as for eta_1 alone.
      leakage_adaptation_rate_1_s2: 10.0
      # Assumption: leakage is never negative (it always costs flow).
      eta_2_min_m_s: 0.0
      # Assumption: wear triples the leakage (bench tracking's perturbed plant is a design
      # case); 4x nominal leaves margin: 7.2 mm/s.
      eta_2_max_m_s: 0.0072
      # Assumption: a new axial-piston pump leaks 2.5 % of rated flow at rated
      # pressure, laminar (volumetric efficiency 97.5 %): 18 cm^3 x 3600 rev/min
      # x 0.025 x 10/28 MPa = 9.64e-6 m^3/s over A_A = 5.3587e-3 m^2: 1.8 mm/s.
      eta_2_initial_m_s: 0.0018
    arc1:
      # Tuned by dcsteer_bench.tune_arc1 (the procedure in its docstring), as are k_2, k_3, eps_3
      # and omega_f below, on the four single-rack tests, nominal and perturbed: saturated at most
      # 3.8 % of the time, no lost front. k_1 = 2 1/s
      # saturated the perturbed square 9.9 % of the time; 1 1/s is a slow position loop (true
      # error up to 3.7 deg on the lab square, 3.4 deg on the perturbed lab sinusoid).
      gain_k1_1_s: 1.0
      # Tuned (tune_arc1): 20 1/s left the nominal square's setpoint never holding, 40 1/s
      # saturated the perturbed square 6.1 % of the time (eps_3 2e7) or left the perturbed lab
      # square's setpoint never holding (eps_3 2e6).
      gain_k2_1_s: 30.0
      # Tuned (tune_arc1): 45 1/s saturated the perturbed square 9.8 % of the time and missed its
      # hold by 6 mm. Section 5.2.3 wants k_3 eta_2/eta_2min below omega_f: 183 1/s at the
      # nominal eta_2 (3x eta_2min) against the 70 rad/s below, not met (tune_arc1's k3 ratio 2.6).
      gain_k3_1_s: 60.0
      # Tuned (tune_arc1): h_3^2/(4 eps_3) = 0.17 1/s at rest (h_3 = 1150 m/s^3), the robust
      # term nearly off; 2e5..2e8 gave worst errors of 6.9-7.3x the tests' limits.
      epsilon_3_m2_s5: 2.0e6
      # Assumption: a third of the eta_3 range.
      disturbance_bound_m_s3: 150.0
      # Assumption: eta_1 = b/m_eq = 2 zeta omega_c = 75 1/s for m_eq = 5000 kg,
      # C_H = 3.3e-13 m^3/Pa (0.4 L at an effective 1.2 GPa), zeta = 0.2;
      # omega_c = 187 rad/s (eq. 5.13), the 30 Hz of section 5.3. Damping x2
      # bounds it by 20..300.
      eta_1_min_1_s: 20.0
      eta_1_max_1_s: 300.0
      eta_1_initial_1_s: 75.0
      # Assumption: scaled so eta_1 moves by tens of 1/s in a second.
      adaptation_rate_eta_1_s3_m2: 5.0e3
      # Assumption: eta_2 = 1/(m_eq C_H) = 6.1e8; bulk modulus -40 % and mass
      # +50 % together give 2.4e8, so 2e8..2e9.
      eta_2_min_1_m4s2: 2.0e8
      eta_2_max_1_m4s2: 2.0e9
      eta_2_initial_1_m4s2: 6.1e8
      # Assumption: scaled so eta_2 moves by 1e8 in a second.
      adaptation_rate_eta_2_1_m10: 1.0e15
      # Assumption: the loss term (1+alpha) A_A eta_2 Q_s of 5.4e-5 m^3/s is
      # 350 m/s^3; bounds 500.
      eta_3_min_m_s3: -500.0
      eta_3_max_m_s3: 500.0
      eta_3_initial_m_s3: 0.0
      # Assumption: scaled so eta_3 moves by hundreds of m/s^3 in a second.
      adaptation_rate_eta_3_1_s2: 5.0e3
      # Tuned (tune_arc1): the lowest of its ladder above k_3 (Arc1Parameters wants k_3 below
      # it); 100 rad/s, passing more of the position noise it differentiates, gave a worst error
      # of 7.3x the tests' limits against 6.9x, and with 400 rad/s (and k_1 15, k_2 40, eps_3
      # 2e4) ARC I was saturated 36-45 % of the time.
      derivative_filter_cutoff_rad_s: 70.0
      # Assumption: critically damped derivative filter (no ringing).
      derivative_filter_damping: 1.0
    pid:
      # Tuned by loop shaping on the nominal plant gamma/s (eq. 5.60, 1000 rpm:
      # gamma = 0.056 m/s) in series with the 125 rad/s swash-plate loop:
      # crossover 20 rad/s (K_p gamma = 20), phase margin 65 deg.
      proportional_gain_1_m: 357.0
      # Integral zero at a quarter of crossover, 5 rad/s: K_i = 5 K_p.
      integral_gain_1_m_s: 1786.0
      # Velocity feedback of 10 % of the pump gain (K_d gamma = 0.1): damps the
      # hydraulic resonance (187 rad/s, see arc1) without slowing the loop much.
      derivative_gain_s_m: 1.79
      # Assumption: 200 rad/s on the measured velocity, above crossover.
      derivative_filter_cutoff_rad_s: 200.0
