# Steering position controller for the linear cylinder of the truck tests
# (section 7.2): give it after arc_controller.yaml; only what the piston area
# changes is here. The cylinder is dcsteer_plant config/actuator_linear.yaml.
steering_controller:
  ros__parameters:
    actuator:
      # actuator_linear.yaml: 2.5 in bore, 1.5 in through rod:
      # pi/4 (0.0635^2 - 0.0381^2) = 2.0268e-3 m^2.
      piston_area_a_m2: 2.0268e-3
      # The through rod gives equal areas on both sides: alpha = 1.
      area_ratio: 1.0
    arc2:
      # Tuned on the batch loop (dcsteer_bench.bench_tracking): the linear transducer
      # has no output filter (table 7.1), but at standstill the tires' twist (2e5 N m/rad)
      # and the oil make a stiff, lightly damped load; a z_1 loop gain of 39.6 1/s
      # limit-cycled at 10 Hz in the perturbed dry park (1 mm at steady state) against the
      # swash plate's rate limit. k_1 = 10 1/s with the robust term below gives 19.5 1/s.
      gain_k1_1_s: 10.0
      # Gamma = 200 1/s^2 against K = 19.5 1/s: the (z_1, eta~) dynamics
      # z'' + K z' + Gamma z = 0 are damped at K / (2 sqrt(Gamma)) = 0.69; slower
      # adaptation (60 1/s^2, overdamped) raised the perturbed sinusoid's error by 30 %.
      adaptation_rate_1_s2: 200.0
      # The single rack's bound on the pump losses, 5.4e-5 m^3/s (arc_controller.yaml),
      # over the smaller piston: 26.6 mm/s; bounds 30 mm/s.
      eta_1_min_m_s: -0.030
      eta_1_max_m_s: 0.030
      # Assumption: |d~| <= 10 mm/s, a third of the eta_1 range, as for the single rack.
      disturbance_bound_m_s: 0.010
      # eps_1 = 4e-4 m^2/s keeps h^2/(4 eps_1) = 9.5 1/s with
      # h = 0.06 + 2.8 x 0.019 + 0.010 = 0.123 m/s, so the z_1 loop gain is 19.5 1/s;
      # the guaranteed ball sqrt(eps_1/k_1) is 6.3 mm (eq. 5.77), the worst case.
      epsilon_1_m2_s: 4.0e-4
      # The single rack's nominal leakage, 9.64e-6 m^3/s at 10 MPa
      # (arc_controller.yaml), over the smaller piston: 4.76 mm/s.
      eta_2_initial_m_s: 0.00476
      # Assumption: 4x nominal, as for the single rack: 19 mm/s.
      eta_2_max_m_s: 0.019
      # Gamma_2 = 50 1/s^2: at 18 MPa Gamma_2 phi_2^2 = 162 1/s^2, with Gamma_1
      # 362 1/s^2 in all: damping 0.51 at a reversal.
      leakage_adaptation_rate_1_s2: 50.0
    arc1:
      # Tuned by dcsteer_bench.tune_arc1 (the procedure in its docstring), as are k_2, k_3, eps_3
      # and omega_f below, on the five linear tests, nominal and perturbed: saturated at most
      # 2.8 % of the time, no lost front (with the single rack's gains: 41-88 %, and the front lost
      # in 2 of 10 runs). 8 1/s: the nominal step's setpoint never held; 3 1/s lost the front in
      # one of the runs.
      gain_k1_1_s: 5.0
      # Tuned (tune_arc1): 15 1/s missed the perturbed dry park's hold by 2.0 mm (9.7x its
      # 0.2 mm), 30 1/s left the nominal step's setpoint never holding.
      gain_k2_1_s: 20.0
      # Tuned (tune_arc1): 20 1/s left the nominal step never holding, 45 1/s missed the perturbed
      # dry park's hold by 1.6 mm. Section 5.2.3's k_3 eta_2/eta_2min = 263 1/s at the initial
      # eta_2 (8.75x eta_2min) against 50 rad/s: not met (tune_arc1's k3 ratio 5.3).
      gain_k3_1_s: 30.0
      # Tuned (tune_arc1): h_3^2/(4 eps_3) = 0.017 1/s at rest, the robust term off; 2e6 and 2e8
      # missed the perturbed dry park's hold by 1.9-2.0 mm.
      epsilon_3_m2_s5: 2.0e7
      # Tuned (tune_arc1): the bottom of its ladder; 70 rad/s missed the perturbed low-speed lane
      # change's 0.1 mm hold by 1.1 mm (11x), 150 rad/s saturated the dry park 15-21 % of the time.
      derivative_filter_cutoff_rad_s: 50.0
      # Assumption: eta_2 = 1/(m_eq C_H) with m_eq = 6 kg + 17 kg m^2 / (0.15 m)^2 = 762 kg
      # and C_H = 0.9 L (5 m of hose, 20 cm^3 dead volume, half the 250 mm stroke) at
      # 1.2 GPa = 7.5e-13 m^3/Pa: 1.75e9. Bulk modulus -40 % and mass +50 % give 7.0e8.
      eta_2_initial_1_m4s2: 1.75e9
      eta_2_max_1_m4s2: 2.5e9
      # Assumption: eta_1 = 2 zeta omega_c with omega_c = A_A sqrt(2 eta_2) = 120 rad/s
      # (eq. 5.13), zeta = 0.2: 48 1/s.
      eta_1_initial_1_s: 48.0
    pid:
      # Loop shaping as for the single rack (arc_controller.yaml): gamma at 1000 rpm on
      # the 20.3 cm^2 piston is 0.148 m/s, crossover 20 rad/s: K_p = 20 / gamma.
      proportional_gain_1_m: 135.0
      # Integral zero at a quarter of crossover, 5 rad/s: K_i = 5 K_p.
      integral_gain_1_m_s: 676.0
      # Velocity feedback of 10 % of the pump gain: K_d = 0.1 / gamma.
      derivative_gain_s_m: 0.676
