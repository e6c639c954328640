# The fail-safe supervisor on the linear cylinder of the truck tests (section 7.2): give it
# after failsafe_supervisor.yaml; only what the cylinder changes is here (dcsteer_plant's
# actuator_linear.yaml, as if identified on it).
failsafe_supervisor:
  ros__parameters:
    flow:
      # 2.5 in bore, 1.5 in through rod: pi/4 (0.0635^2 - 0.0381^2) = 2.0268e-3 m^2.
      piston_area_m2: 2.0268e-3
      # (250 mm / 2) x A + 20 cm3 dead + 630 cm3 line, at mid-stroke.
      chamber_volume_m3: 9.03e-4
      # Table 7.1: the potentiometric transducer has no output filter.
      position_settling_s: 0.0
