# Timing of the whole graph in lockstep simulation; every node gets this file.
/**:
  ros__parameters:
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
# Only the recorder follows the plant's /clock, so its log times are the simulation's. Every other
# node computes from its inputs' stamps (the step) and is spared a 1 kHz /clock: in the composed
# chain each /clock woke four time sources (7 % less CPU a step for the chain in A/B pairs: docs/benchmarks/sim_time_ab.txt).
recorder:
  ros__parameters:
    use_sim_time: true
