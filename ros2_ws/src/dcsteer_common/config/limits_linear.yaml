# Limits shared by every node of the graph, linear cylinder of the truck tests
# (section 7.2).
# Given to every node (/**), read under the prefix "limits.".
/**:
  ros__parameters:
    limits:
      # dcsteer_plant config/actuator_linear.yaml: 250 mm stroke (end stops at +/-125 mm);
      # 10 mm kept from the stops.
      piston_position_max_m: 0.115
      # The single rack's road wheel rate at 0.0273 m/s (appendix A) on the 0.15 m steering
      # arm is 0.09 m/s; the 18 cm3/rev pump at 600 rev/min (eta about 0.93) over the 20.3 cm2
      # piston gives 0.083 m/s, so 0.08 m/s.
      piston_velocity_max_m_s: 0.08
      # Assumption: FL60 front wheel cut of about 45 degrees.
      road_wheel_angle_max_rad: 0.785
      beta_max: 1.0
      # Section 7.1: the proportional valve takes -10..10 V.
      valve_voltage_max_v: 10.0
      # Assumption: a tag/pusher axle steers a few degrees; 8 degrees.
      rear_wheel_angle_max_rad: 0.14
      # Assumption: electric motor at a steering gear input (section 7.3.2), 20 deg/s.
      rear_wheel_rate_max_rad_s: 0.35
      # Assumption: 8 kN m, inside the 10 kN m the brakes give (0.1 g on one side of the
      # 2 m track of the 11 t truck, fl60_truck.yaml); section 6.3 keeps it temporary.
      yaw_moment_max_nm: 8000.0
      # Assumption: 3 m/s^2, inside the 4 m/s^2 the brakes take (fl60_truck.yaml); the supervisor's
      # SAFE_STOP request is cut to it.
      deceleration_max_m_s2: 3.0
      # Assumption: ZF ReAX-class tactile device (section 7.2.6), 10 N m at the rim.
      handwheel_torque_max_nm: 10.0
      # Assumption: five control periods at 1 kHz.
      input_timeout_s: 0.005
