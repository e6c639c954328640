# The simulated truck on CAN (truck_can_sim): the bus it serves on 127.0.0.1.
# `scripts/dcsteer sim --plant can` picks a free port for each run.
plant:
  ros__parameters:
    can_server:
      port: 54701
      channel: dcsteer_truck
      dbc_file: ""
      # Assumption: an I/O module's watchdog trips after 3 missed frames (3 ms for the valve), a
      # common setting. The command then takes its signals' start values (GenSigStartValue in dcsteer.dbc):
      # 0 V at the valve, 0 rpm at the charge pump, and the clutch engaged (the mechanical path, section 6.1).
      command_timeout_cycles: 3
