# The run of the simulated truck; `scripts/dcsteer sim` overrides sim.* from its options.
plant:
  ros__parameters:
    sim:
      scenario: double_lane_change
      speed_m_s: 20.0
      engine_speed_rpm: 1400.0
      # ISO 3888-1: lane offset 3.5 m
      path_size_m: 3.5
      amplitude_rad: 0.0
      frequency_hz: 0.0
      seed: 1
      duration_s: 10.0
      faults: ""
      # Wait for the recorder before step 0 so that the bag starts at t = 0.
      wait_for_subscribers_s: 30.0
      # The control nodes answer step 0 within a second of starting; 60 s means one is missing.
      startup_timeout_s: 60.0
      # The control chain answers every step, the fail-safe supervisor every vehicle step.
      lockstep_inputs: "valve,charge_pump,handwheel_torque,rear_axle,clutch,yaw_request"
