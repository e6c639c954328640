# The CAN bridge. On the truck: interface socketcan, channel can0 (set up with
# `ip link set can0 up type can bitrate 1000000 dbitrate 5000000 fd on`).
# `scripts/dcsteer sim --plant can` points it at the simulated truck's bus instead.
can_bridge:
  ros__parameters:
    can:
      interface: socketcan
      channel: can0
      # dcsteer.dbc: the 1 ms steering frames are CAN FD (1 Mbit/s nominal, 5 Mbit/s data).
      fd: true
      dbc_file: ""
      # The bus may come up after the bridge (the simulated truck serves it when it starts).
      open_timeout_s: 30.0
      # On the truck the bridge starts at once; `scripts/dcsteer sim --plant can` waits for the recorder.
      wait_for_subscribers_s: 0.0
      # Any source address for the standard J1939 groups (CCVS1, VDC2): the truck's engine and
      # brake controllers may sit at any address; pin them with FRAME:ADDRESS;... once known.
      accepted_sources: ""
      # No CAN log by default; a path (.log, .asc, .blf) keeps every frame, for `scripts/dcsteer replay-can`.
      log_file: ""
