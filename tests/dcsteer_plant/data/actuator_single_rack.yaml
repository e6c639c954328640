# Single rack cylinder with rotary output (ZF RCS40, section 7.1.1), replacing the
# FL60 steering gear (appendix A.1.1). Give it to the plant after fl60_truck.yaml.
plant:
  ros__parameters:
    actuator:
      # Section 7.1.1: sector shaft output to the Pitman arm.
      output: rotary
      # Appendix A.2.1: piston radius 1.626 in, diameter 3.252 in.
      bore_m: 0.0826008
      # The rack piston has no rod on either side: A_A = A_B, alpha = 1.
      rod_a_m: 0.0
      rod_b_m: 0.0
      # Assumption: same size as the steering gear it replaces, about 5.5 handwheel turns
      # lock to lock at 0.538 in/rev (appendix A): 75 mm.
      stroke_m: 0.075
      # Assumption: the gear's sector pitch radius (steering_gear in fl60_truck.yaml).
      pitch_radius_m: 0.0457
      # Assumption: Pitman arm and steering arm of equal length.
      linkage_ratio: 1.0
      # Assumption: piston and rack 8 kg plus the sector shaft (0.05 kg m2 / r^2 = 24 kg).
      moving_mass_kg: 30.0
      # Assumption: seal viscous friction, 3000 N s/m.
      viscous_damping_n_s_m: 3000.0
      # Assumption: seal and gear friction, about 1 bar over the piston area (536 N).
      coulomb_friction_n: 600.0
      # Assumption: breakaway a third above sliding friction.
      breakaway_friction_n: 800.0
      # Assumption: 0.05 L/min across the piston at 100 bar.
      internal_leakage_m3_s_pa: 8.3e-14
      # Assumption: 20 cm3 of port and end volume per chamber.
      dead_volume_m3: 2.0e-5
      # Assumption: 1.5 m of 1/2 in hose from a pump in the engine compartment.
      line_volume_a_m3: 1.9e-4
      line_volume_b_m3: 1.9e-4
      # Assumption: steel end stop contact; 0.1 mm deflection under the 110 kN of the relief pressure.
      end_stop_stiffness_n_m: 1.0e9
      end_stop_damping_n_s_m: 2.0e5
      # Section 7.1.4: tilt sensor on the Pitman arm (table 7.2).
      position_sensor: tilt
