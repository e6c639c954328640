# When a front the fail-safe supervisor has declared lost is silenced: by the CAN bridge on the truck, and
# by the simulated plant on topics, which is the bridge and the truck in one (docs/failsafe.md).
/**:
  ros__parameters:
    front_silence:
      # Once /failsafe/status says the front is lost, its valve is parked while the supervisor is heard.
      # Assumption (no source): 0.2 s, twenty vehicle periods, beyond the one-period lag of its commands
      # and a few lost frames.
      supervisor_timeout_s: 0.2
