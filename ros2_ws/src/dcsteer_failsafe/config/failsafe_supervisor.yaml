# Rear-axle fail-safe supervisor (dcsteer_failsafe.supervisor, chapter 6). Limits (rear
# wheel angle and rate, yaw moment) come from dcsteer_common's limits file.
failsafe_supervisor:
  ros__parameters:
    # Assumption: 8 mm of piston (about 10 degrees of road wheel) for 50 ms. ARC II's worst
    # error on the perturbed truck is 2.7 mm (bench tracking), PID's 3.2 mm; a front that
    # cannot hold 8 mm is not steering. Section 6 names the failures (pump flow, electrics,
    # CAN), not thresholds.
    tracking_error_max_m: 0.008
    fault_confirm_s: 0.05
    # Assumption: saturated, the error may be the setpoint outrunning the pump (9.4 mm at a
    # 600 rev/min pump in the linear step of bench tracking); 15 mm for 0.2 s is not that.
    tracking_error_saturated_max_m: 0.015
    saturated_confirm_s: 0.2
    # swash_plate_controller.yaml: the swash-plate loop is tuned to 125 rad/s.
    swash_plate_bandwidth_rad_s: 125.0
    # Appendix A: the charge pump strokes the plate from -100 % to +100 % in 0.15 s.
    swash_plate_rate_max_1_s: 13.3
    # Measured (bench tracking, 54 runs, ARC I, ARC II and PID, nominal and perturbed): the
    # residual of a healthy plate, low-passed at 30 rad/s, stays under 0.065 (PID's squares).
    # Assumption: 0.1 for 20 ms, 1.5 times that.
    beta_error_max: 0.1
    beta_residual_cutoff_rad_s: 30.0
    beta_confirm_s: 0.02
    # Assumption: 20 ms (20 steps) beyond the flow residual's threshold (flow below), which holds
    # the model's uncertainty already; a jump of the reading is then a fault 20 ms later.
    flow_residual_confirm_s: 0.02
    # Assumption: the steering controller's own floor (arc_controller.yaml): below it gamma
    # of eq. 5.60 is near 0 and the ARC holds its output.
    pump_speed_min_rpm: 300.0
    # Assumption: half of the 20 bar charge pressure over the 1 bar tank (fl60_truck.yaml):
    # below it the swash-plate control (appendix A.4) has no power.
    charge_pressure_min_pa: 1.0e6
    # Measured: a full-rate handwheel step on the linear cylinder draws the charge line down to
    # 1.2 bar for 60 ms (the replenishing flow outruns the 2 cm3/rev charge pump); a lost
    # charge pump stays down. Assumption: 0.3 s tells them apart.
    charge_pressure_confirm_s: 0.3
    # Assumption: 0.1 s of held steering-controller output (100 steps at 1 kHz).
    controller_hold_confirm_s: 0.1
    # Assumption: armed once every input has come for 0.2 s in a row, so a start-up (a
    # real-time graph still matching) is never a lost front; a front dead from the start
    # is handed over as soon as it is armed.
    arm_after_s: 0.2
    # Assumption: at standstill (key-on before the engine runs, a stall, start-stop) a low
    # pump speed is no loss of steering: below 0.5 m/s a front fault is DEGRADED only, and a
    # lost front healthy again for 1 s there is trusted again.
    standstill_speed_m_s: 0.5
    rearm_after_s: 1.0
    # Assumption: a rear axle that drops out, a vehicle state that stops, a speed below the
    # rear axle's change the fallback after 0.1 s (ten vehicle-state periods), not on one
    # late frame.
    fallback_confirm_s: 0.1
    # The rear axle steers from the speed the model below is evaluated at (2 m/s): slower, its
    # desired yaw rate would be the model's at 2 m/s; the clutch path serves (section 6.1).
    rear_axle_speed_min_m_s: 2.0
    # Assumption: |k_yr| of eq. 6.26 (the seed gives no number): 0.5 rad per rad/s, a loop
    # gain of 0.8 with the rear axle's steady yaw gain of -1.57 rad/s per rad at 20 m/s.
    yaw_rate_gain_s: 0.5
    # Assumption: a lost front whose cylinder chambers both stay below 3 bar absolute is
    # castered: a burst hose vents a chamber to the tank (1 bar), while trapped oil, or the
    # charge pressure through the check valves (20 bar, fl60_truck.yaml), holds a locked one.
    caster_pressure_max_pa: 3.0e5
    # Section 7.3: on the truck with its front castered, the locked front's filter (6.16) with
    # the feedback (6.26) tracked better than (6.24), the free wheels staying near the centre;
    # bench failsafe's castered rows measure the same on the simulated truck.
    castered_front_filter: locked
    # Section 6.1 (figures 6.1, 6.2): the FL60's single rack keeps the worm screw, the
    # linear cylinder a manual gearbox in parallel; both have the clutch path.
    clutch_installed: true
    # Assumption: yaw-rate loop of differential braking at 5 1/s.
    yaw_moment_gain_1_s: 5.0
    # Assumption: section 6.3 says "only temporarily"; 10 s to leave the road.
    differential_braking_max_s: 10.0
    # Assumption: 2 m/s^2 (0.2 g), a firm stop that a load and the traffic behind tolerate, half
    # the FL60's service-brake limit (fl60_truck.yaml); from 25 m/s it stands after 12.5 s and
    # 156 m. The seed names the stop (section 6.3), not its deceleration.
    safe_stop_deceleration_m_s2: 2.0
    flow:
      # The supervisor's model of the steering circuit is the nominal single rack of dcsteer_plant's
      # fl60_truck.yaml and actuator_single_rack.yaml, as if identified on it; the linear cylinder's
      # is in failsafe_supervisor_linear.yaml. Table 7.3: the 18 cm3/rev P1 pump.
      pump_displacement_m3_rev: 18.0e-6
      # Appendix A.2.1: pi (1.626 in)^2, no rod on either side.
      piston_area_m2: 5.3587e-3
      # The pump's laminar leakage at 1000 rev/min and half displacement, (0.02 + 0.005 x 0.28 +
      # 0.005 x 0.5) x 18 cm3 x 60 rev/s / 280 bar = 9.2e-13, plus the cylinder's 8.3e-14 m3/(s Pa).
      leakage_m3_s_pa: 1.0e-12
      # (75 mm / 2) x A + 20 cm3 dead + 190 cm3 line, at mid-stroke.
      chamber_volume_m3: 4.11e-4
      # fl60_truck.yaml: 1.2 GPa effective.
      bulk_modulus_pa: 1.2e9
      # fl60_truck.yaml: the high-pressure reliefs open 190 bar over the charge gallery and pass
      # 40 L/min at 10 bar over that.
      relief_above_charge_pa: 1.9e7
      relief_conductance_m3_s_pa: 6.7e-10
      # Table 7.2: the Pitman arm's tilt sensor settles to 90 % in 0.1 s.
      position_settling_s: 0.1
      # Assumption: a quarter second of memory: a relief's uncertain flow is forgotten within a
      # second, and a 4.6 mm/s drift (0.1 rad/s at the tilt sensor) builds 1.1 mm against it.
      horizon_s: 0.25
      # Assumption: smooths the reading's 0.1 degree steps (80 um of piston) over 50 ms.
      cutoff_rad_s: 20.0
      # The threshold: each term is a bound of the model's error, and the healthy runs measure it.
      # bench tracking (54 runs: 3 laws, 9 tests, nominal and perturbed: leakage x3, bulk modulus
      # -40 %) and bench failsafe (20 runs at twice the sensors' noise) print the residual's
      # largest share of its threshold once armed: at most 0.31 on the nominal plant, 0.80 on the
      # perturbed one. Assumption: 0.2 mm/s of what the model leaves out at any pressure.
      velocity_uncertainty_m_s: 0.0002
      # Assumption: the leakage may be 4x the nominal (worn pump), as the ARC's eta_2 bound says.
      leakage_uncertainty_m3_s_pa: 3.0e-12
      # The potentiometer's 0.5 % linearity (fl60_truck.yaml).
      beta_uncertainty: 0.005
      # Assumption: the effective bulk modulus may be half the nominal (air, hose swell).
      compression_uncertainty: 1.0
      # Assumption: 2 bar for a pressure over the charge pressure, two transducers' 0.625 bar
      # linearity and about two standard deviations of their 0.25 bar noise (fl60_truck.yaml).
      pressure_uncertainty_pa: 2.0e5
      # Assumption: four steps of the tilt sensor's 0.1 degree (table 7.2) over its 45.7 mm pitch
      # radius, 0.3 mm, above its 0.05 degree noise (40 um).
      residual_floor_m: 3.0e-4
    vehicle:
      # The supervisor's model is the nominal truck of dcsteer_plant's fl60_truck.yaml, as
      # if identified on it (section 6.2.2 fits I_v and the C_i to measured yaw rates).
      mass_kg: 11000.0
      yaw_inertia_kg_m2: 58000.0
      front_axle_x_m: 3.25
      drive_axle_x_m: -1.59
      rear_axle_x_m: -2.91
      front_cornering_stiffness_n_rad: 2.5e5
      drive_cornering_stiffness_n_rad: 3.5e5
      rear_cornering_stiffness_n_rad: 3.5e5
      # Assumption: below 2 m/s the model is taken at 2 m/s (it divides by v_x).
      speed_min_m_s: 2.0
