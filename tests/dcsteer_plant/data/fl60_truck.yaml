# The simulated Freightliner FL60 three-axle truck (Nhila 2018, chapters 4, 6, 7):
# pump, circuit, swash plate, vehicle, sensors and driver. The steering
# cylinder is in actuator_single_rack.yaml or actuator_linear.yaml; give both
# files to the plant (the later file wins where they overlap).
# Pressures are absolute unless the name says above_tank.
plant:
  ros__parameters:
    pump:
      # Table 7.3: Parker P1 18 cm3/rev variable axial piston pump.
      displacement_m3_rev: 18.0e-6
      # Assumption: the P1 018 is rated about 3600 rev/min; normalizes the loss table.
      rated_speed_rpm: 3600.0
      # Assumption: the P1 series is rated 280 bar continuous; normalizes the loss table.
      rated_pressure_pa: 28.0e6
      # Section 7.2.5: the pump is driven directly by the engine (the separate GX270).
      drive_ratio: 1.0
      # Appendix A.2.1: minimum engine speed 600 rev/min.
      engine_idle_speed_rpm: 600.0
      # Table 7.6: the GX270 makes its net power at 3600 rev/min.
      engine_max_speed_rpm: 3600.0
      # Assumption: 2 % of rated flow leaks at rated pressure (laminar), so that
      # eta_vol is about 0.9-0.95 at 600 rev/min and 100 bar as appendix A assumes.
      k_q_001: 0.02
      # Assumption: leakage grows slightly with speed (0.5 % at rated speed and pressure).
      k_q_011: 0.005
      # Assumption: leakage grows slightly with displacement (0.5 % at full).
      k_q_101: 0.005
      # Assumption: small turbulent part, 0.5 % at rated pressure.
      k_q_002: 0.005
      # Assumption: breakaway torque 1 % of rated (80 N m), figure 4.3 trend.
      k_t_000: 0.01
      # Assumption: viscous torque 1 % of rated at rated speed.
      k_t_010: 0.01
      # Assumption: churning torque 1 % of rated at rated speed.
      k_t_020: 0.01
      # Assumption: pressure friction 2 % of rated at rated pressure.
      k_t_001: 0.02
      # Assumption: swash-plate/pressure friction 2 % of rated at full displacement and pressure.
      k_t_101: 0.02
    charge:
      # Section 7.1.6: a 2-cc fixed-displacement gear pump.
      displacement_m3_rev: 2.0e-6
      # Appendix A.2.1: eta_vol = 90 % for the charge pump.
      volumetric_efficiency: 0.9
      # Table 7.5: 12 L/min at most = 2 cm3/rev x 0.9 x 6667 rev/min.
      max_speed_rpm: 6667.0
      # Assumption: 20 bar charge pressure, typical of closed-circuit pumps (P1 charge setting).
      relief_above_tank_pa: 2.0e6
      # Assumption: 12 L/min (table 7.5) pass the charge relief at 2 bar over cracking.
      relief_conductance_m3_s_pa: 1.0e-9
      # Assumption: 0.3 bar check valve cracking pressure (common replenishing check).
      check_cracking_pa: 3.0e4
      # Assumption: 20 L/min at 1 bar over cracking.
      check_conductance_m3_s_pa: 3.3e-9
      # Assumption: 0.3 L of charge gallery, filter and hoses.
      line_volume_m3: 3.0e-4
    circuit:
      # Assumption: vented reservoir at atmospheric pressure.
      tank_pressure_pa: 1.0e5
      # Assumption: 1.2 GPa effective bulk modulus of mineral oil with some hose compliance.
      bulk_modulus_pa: 1.2e9
      # Assumption: the high side limited at 210 bar (190 bar over the 20 bar low side), so the
      # single rack (appendix A, eq. A.1) overcomes the dry-park moment below (about 4 kN m) with
      # margin; P1 is rated 280 bar. The relief passes into the low side, as the combined check
      # and relief valves of closed-circuit pumps do (e.g. US Army TM 5-3895-382-24, 11-9: "high-
      # pressure oil flows through the relief valve to the low-pressure side of the pump"), so a
      # stroke against it does not drain the charge circuit.
      relief_above_low_side_pa: 19.0e6
      # Assumption: 40 L/min pass a relief at 10 bar over cracking.
      relief_conductance_m3_s_pa: 6.7e-10
      # Assumption: anti-cavitation refill, 60 L/min at 1 bar below tank.
      cavitation_conductance_m3_s_pa: 1.0e-8
      # Assumption: a burst hose passes 60 L/min at 1 bar.
      hose_burst_conductance_m3_s_pa: 1.0e-8
      # Added after the reference was recorded: closed, so the reference still holds (the bypass
      # itself is tested in test_truck.py).
      clutch_bypass_conductance_m3_s_pa: 0.0
    swash_plate:
      # Table 7.4: +/-10 V command for +/-100 % spool.
      valve_gain_1_v: 0.1
      # Section 7.1.6: over 100 Hz bandwidth.
      valve_natural_frequency_rad_s: 628.0
      # Assumption: a well-damped proportional valve; with 628 rad/s a 0-100 % step takes
      # under 10 ms (table 7.4).
      valve_damping_ratio: 0.7
      # Table 7.4 / appendix A: rated 40 L/min at 35 bar per metering edge; at 20 bar of
      # charge pressure split over two edges and the spring load about 8 bar per edge
      # remain: 40 x sqrt(8/35) = 19.1 L/min.
      valve_flow_gain_m3_s: 3.19e-4
      # Assumption: 5 % spool overlap (0.5 V), typical of a proportional, not a servo, valve;
      # the swash-plate controller inverts the same nominal deadband.
      valve_overlap_fraction: 0.05
      # Assumption: pressure gain of the linearized valve (4.12), 0.12 L/min per 10 bar.
      valve_pressure_gain_m3_s_pa: 2.0e-12
      # Appendix A.1.3: D_DC = 0.022 m.
      control_bore_m: 0.022
      # Appendix A.1.3: H_DC = 0.054 m from -100 % to +100 % (the stroke spans beta -1..1).
      control_stroke_m: 0.054
      # Assumption: the centering springs need 8 bar across the control piston at full stroke.
      spring_pressure_full_pa: 8.0e5
      neutral_return_time_s: 0.1
    steering_geometry:
      # Assumption: 7 degrees kingpin inclination, typical of a US medium-duty I-beam axle.
      kingpin_inclination_rad: 0.122
      # Assumption: 3 degrees caster.
      caster_rad: 0.052
      # Assumption: 0.1 m kingpin offset at the ground (scrub radius) with 22.5 in wheels.
      kingpin_offset_m: 0.10
      # Assumption: 11R22.5 loaded radius 0.49 m.
      tire_radius_m: 0.49
      # Assumption: 0.06 m pneumatic trail of a truck tire at small slip.
      pneumatic_trail_m: 0.06
      # Assumption: FL60 front track 2.05 m.
      front_track_m: 2.05
      # Assumption: loaded straight truck, centre of gravity 1.2 m high.
      cg_height_m: 1.2
      # Assumption: tire, wheel, hub and drum about the kingpin, 8.5 kg m2 per side.
      road_wheel_yaw_inertia_kg_m2: 17.0
      # Assumption: dry asphalt, 0.8.
      scrub_friction_coefficient: 0.8
      # Assumption: sqrt(B^2/8 + d^2) with 0.25 m patch width and d = 0.1 m, about 0.115 m,
      # so the dry-park moment is 0.8 x 44 kN x 0.115 m = 4.1 kN m (the worst case, section 5.4).
      scrub_lever_m: 0.115
      # Assumption: twist stiffness of both front tires at the kingpins, 2e5 N m/rad.
      scrub_torsional_stiffness_nm_rad: 2.0e5
      # Assumption: the twist relaxes within about one contact length of rolling.
      scrub_relaxation_length_m: 0.5
      # The elasto-plastic patch the reference runs were recorded with.
      scrub_patch_rings: 1
    vehicle:
      # Assumption: FL60 6x4 straight truck with the test equipment, partly loaded, 11 t.
      mass_kg: 11000.0
      # Assumption: radius of gyration 2.3 m: 11000 x 2.3^2.
      yaw_inertia_kg_m2: 58000.0
      # Assumption: 5.5 m wheelbase to the tandem centre, front axle load 4.5 t of 11 t:
      # x1 = 5.5 x (1 - 4.5/11) = 3.25 m.
      front_axle_x_m: 3.25
      # Assumption: tandem spread 1.32 m about its centre at -2.25 m.
      drive_axle_x_m: -1.59
      # Assumption: the steerable rear (tag) axle of section 7.3.2 is the last one.
      rear_axle_x_m: -2.91
      # Assumption: two 11R22.5 steer tires at 22 kN, about 2200 N/deg each.
      front_cornering_stiffness_n_rad: 2.5e5
      # Assumption: four dual tires at 16 kN, about 1600 N/deg each.
      drive_cornering_stiffness_n_rad: 3.5e5
      # Assumption: as the drive axle.
      rear_cornering_stiffness_n_rad: 3.5e5
      # Assumption: 4.5 t on the front axle (FL60 front axle rated 12,000 lb).
      front_axle_load_n: 44100.0
      # Assumption: dry asphalt.
      road_friction_coefficient: 0.8
      # Assumption: below 0.5 m/s slip angles use 0.5 m/s (no division by zero at standstill).
      low_speed_limit_m_s: 0.5
      # Assumption: differential braking of 0.1 g on one side of a 2 m track, 11 t: 10 kN m.
      yaw_moment_max_nm: 10000.0
      # Added after the reference was recorded; its runs never brake.
      deceleration_max_m_s2: 4.0
    rear_axle:
      # Assumption: the tag axle steers up to 9 degrees (limits use 8 degrees, inside).
      angle_max_rad: 0.16
      # Assumption: electric motor at the steering gear input (section 7.3.2), 23 deg/s.
      rate_max_rad_s: 0.40
      # Assumption: position servo bandwidth 15 rad/s.
      bandwidth_rad_s: 15.0
    steering_gear:
      # Appendix A.2.1: worm lead 0.538 in/rev.
      worm_lead_m_rev: 0.0136652
      # Assumption: sector pitch radius 45.7 mm, so the 75 mm of travel turn the Pitman arm
      # +/-47 degrees; the single rack has the same size (appendix A.1.1).
      sector_pitch_radius_m: 0.0457
      # Assumption: Pitman arm and steering arm of equal length.
      linkage_ratio: 1.0
      # Assumption: column, clutch and gear compliance, 5e4 N m/rad at the kingpins
      # (113 N m/rad at the rim through the 21:1 gear).
      clutch_stiffness_nm_rad: 5.0e4
      # Assumption: damping of the engaged path at the kingpins.
      clutch_damping_nm_s_rad: 2.0e3
    handwheel:
      # Assumption: rim, column and ReAX rotor (section 7.2.6).
      inertia_kg_m2: 0.04
      # Assumption: column bearings and device.
      damping_nm_s_rad: 0.2
      # Assumption: ZF ReAX-class device, 12 N m at most (limits use 10 N m, inside).
      device_torque_max_nm: 12.0
      # Assumption: driver arm stiffness 20 N m/rad (driver model literature, 10-40).
      hands_stiffness_nm_rad: 20.0
      # Assumption: driver arm damping.
      hands_damping_nm_s_rad: 1.5
      # Assumption: a strong driver manages 30 N m at the rim.
      hands_torque_max_nm: 30.0
    driver:
      # Assumption: the driver has learnt the steer-by-wire's ratio at lane-change speed, about
      # 24:1 at 20 m/s (handwheel_feedback.yaml schedules 12:1 parking to 26:1 at 25 m/s).
      steering_ratio: 24.0
      # Assumption: pure pursuit preview 4 m at standstill.
      lookahead_min_m: 4.0
      # Assumption: plus 1.2 s of travel; with 0.8 s the 20 m/s lane change overshot the side
      # lane by 0.7 m and the exit lane by 1.3 m, with 1.2 s by -0.1 m and 0.8 m (batch runs).
      lookahead_time_s: 1.2
      # Assumption: pulling over, the driver steers for the shoulder 4 s after the start (2 s after
      # the fault of bench failsafe's lane keeping: a reaction, then a look in the mirror), moves onto
      # it over 5 s of travel (0.7 m/s^2 at most for 3.6 m: a calm lane change), then brakes at
      # 2 m/s^2, a firm stop short of an emergency (the FL60's service brakes give 6, limits.yaml).
      pull_over_start_s: 4.0
      pull_over_shift_s: 5.0
      pull_over_deceleration_m_s2: 2.0
    integrator:
      # The pressure, piston, valve and vehicle equations are solved implicitly (BDF2) at
      # the control period (1 ms), one internal step; tests compare against 0.1 ms.
      substeps: 1
    sensors:
      piston_position_m:
        # Table 7.1: 360 mm range, centred on mid-stroke.
        range_min: -0.18
        range_max: 0.18
        # Assumption: 16-bit ADC of the MicroAutobox II over the 360 mm.
        resolution: 5.5e-6
        # Table 7.1: independent linearity 0.05 % of 360 mm.
        linearity: 1.8e-4
        # Table 7.1: repeatability under 0.01 mm, taken as 3 sigma.
        noise_std: 3.3e-6
        # Analog, sampled every control period.
        update_period_s: 0.0
        settling_time_s: 0.0
      pitman_arm_angle_rad:
        # Table 7.2: +/-60 degrees.
        range_min: -1.0472
        range_max: 1.0472
        # Table 7.2: 0.1 degree.
        resolution: 0.001745
        # Table 7.2: +/-0.5 degree.
        linearity: 0.008727
        # Assumption: 0.05 degree of noise.
        noise_std: 0.00087
        update_period_s: 0.0
        # Table 7.2: settling 0.1...10 s to 90 %, set to the fastest.
        settling_time_s: 0.1
      beta:
        # Section 7.1.6: potentiometer over the swash-plate swing.
        range_min: -1.05
        range_max: 1.05
        # Assumption: 12-bit effective resolution over 0-5 V.
        resolution: 0.0005
        # Assumption: 0.5 % linearity of a conductive-plastic potentiometer.
        linearity: 0.005
        # Assumption: 0.1 % noise.
        noise_std: 0.001
        update_period_s: 0.0
        settling_time_s: 0.0
      pressure_pa:
        # Assumption: 0-250 bar gauge transducers (section 7.2.2 names them, no table).
        range_min: 1.0e5
        range_max: 25.1e6
        # Assumption: 16-bit ADC.
        resolution: 400.0
        # Assumption: 0.25 % of full scale.
        linearity: 62500.0
        # Assumption: 0.1 % of full scale.
        noise_std: 25000.0
        update_period_s: 0.0
        settling_time_s: 0.0
      pump_speed_rpm:
        # SAE J1939 engine speed (SPN 190): 0.125 rpm/bit, every 10 ms.
        range_min: 0.0
        range_max: 8031.875
        resolution: 0.125
        linearity: 0.0
        noise_std: 2.0
        update_period_s: 0.01
        settling_time_s: 0.0
      vehicle_speed_m_s:
        # SAE J1939 CCVS wheel-based speed (SPN 84): 1/256 km/h per bit, every 100 ms.
        range_min: 0.0
        range_max: 69.72
        resolution: 0.001085
        linearity: 0.0
        # Assumption: 0.05 m/s of wheel speed noise.
        noise_std: 0.05
        update_period_s: 0.1
        settling_time_s: 0.0
      yaw_rate_rad_s:
        # SAE J1939 VDC2 yaw rate (SPN 1808): 1/8192 rad/s per bit, +/-3.92 rad/s, every 10 ms
        # (section 7.3.2 names VDC2).
        range_min: -3.92
        range_max: 3.92
        resolution: 0.000122
        linearity: 0.0
        # Assumption: 0.002 rad/s of gyro noise.
        noise_std: 0.002
        update_period_s: 0.01
        settling_time_s: 0.0
      lateral_acceleration_m_s2:
        # SAE J1939 VDC2 lateral acceleration (SPN 1809): 1/2048 m/s2 per bit, +/-15.687.
        range_min: -15.687
        range_max: 15.687
        resolution: 0.000488
        linearity: 0.0
        # Assumption: 0.05 m/s2 of accelerometer noise.
        noise_std: 0.05
        update_period_s: 0.01
        settling_time_s: 0.0
      rear_wheel_angle_rad:
        # Assumption: the rear axle system reports its angle on CAN, 0.001 rad, every 10 ms.
        range_min: -0.5
        range_max: 0.5
        resolution: 0.001
        linearity: 0.0
        noise_std: 0.0005
        update_period_s: 0.01
        settling_time_s: 0.0
      handwheel_angle_rad:
        # SAE J1939 steering wheel angle (SPN 1807): 1/1024 rad per bit, +/-31.374 rad;
        # Assumption: the ReAX sends it every 2 ms.
        range_min: -31.374
        range_max: 31.374
        resolution: 0.000977
        linearity: 0.0
        noise_std: 0.0
        update_period_s: 0.002
        settling_time_s: 0.0
      handwheel_torque_nm:
        # Assumption: the ReAX torque sensor, 0.01 N m, every 2 ms.
        range_min: -30.0
        range_max: 30.0
        resolution: 0.01
        linearity: 0.0
        noise_std: 0.02
        update_period_s: 0.002
        settling_time_s: 0.0
