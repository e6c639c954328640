# Timing of the whole graph in lockstep simulation; every node gets this file.
/**:
  ros__parameters:
    # Nodes follow the plant's /clock.
    use_sim_time: true
    graph:
      mode: lockstep
      # Section 7.1: the dSPACE controller ran the ARC at 1 kHz.
      control_period_s: 0.001
      # Assumption: J1939 vehicle speed and yaw rate come at 100 Hz.
      vehicle_period_steps: 10
      # A lost command is held after this much wall time (a lost frame on a
      # bus); 0.5 s is far above a step's ~1 ms so it only fires on real loss.
      command_timeout_s: 0.5
