# The player's settings; `scripts/dcsteer replay` adds a file with bag_path and the options given.
player:
  ros__parameters:
    rate: 1.0
    include_regex: ".*"
    # The recorder's own diagnostics and rosout lines are history, not inputs of a new run.
    exclude_regex: "^/rosout$|^/parameter_events$"
    loop: false
    start_offset_s: 0.0
    publish_clock: true
    # 1 ms: the control rate, so sim-time nodes see every step.
    clock_period_s: 0.001
    # Discovery on localhost takes a few hundred ms; subscribers that join later miss the start.
    start_delay_s: 1.0
    await_readers: ""
    # Assumption: a viewer or a test that asked for a reader starts within a minute.
    await_readers_timeout_s: 60.0
