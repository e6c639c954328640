# The simulated truck on CAN (truck_can_sim): the bus it serves on 127.0.0.1.
# `scripts/dcsteer sim --plant can` picks a free port for each run.
plant:
  ros__parameters:
    can_server:
      port: 54701
      channel: dcsteer_truck
      dbc_file: ""
      # Assumption: an I/O module's watchdog trips after 3 missed frames (3 ms for the valve), a
      # common setting; the valve then falls to 0 V and the charge pump to 0 rpm (GenSigStartValue 0).
      command_timeout_cycles: 3
