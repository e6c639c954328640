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
      # A lost command is held (a lost frame on a bus), and the supervisor steps
      # without a lost input, after this much wall time. It only delays a dead
      # node's detection in wall time: simulated time waits meanwhile. 0.5 s
      # was too short beside the test suite (a stalled process made a replay
      # differ in 4 of 31 status messages); 2 s is far above any stall measured.
      command_timeout_s: 2.0
