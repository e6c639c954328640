# Linear steering cylinder of the truck tests (sections 7.1.2, 7.2.3): a production
# rear-axle steering cylinder on the tie rod, only its two main chambers used.
# Give it to the plant after fl60_truck.yaml.
plant:
  ros__parameters:
    actuator:
      # Section 7.2.3: attached between the front axle and the tie rod.
      output: linear
      # Assumption: 2.5 in bore, typical of rear-axle steering cylinders.
      bore_m: 0.0635
      # Assumption: 1.5 in through rod (rear-axle steering cylinders are double-rod): alpha = 1.
      rod_a_m: 0.0381
      rod_b_m: 0.0381
      # Assumption: 250 mm stroke, inside the 360 mm transducer range (table 7.1).
      stroke_m: 0.25
      # Assumption: the cylinder acts on a 0.15 m steering arm, so +/-125 mm turn the wheels
      # +/-48 degrees.
      pitch_radius_m: 0.15
      # The cylinder drives the steering arm directly.
      linkage_ratio: 1.0
      # Assumption: piston and rods 6 kg.
      moving_mass_kg: 6.0
      # Assumption: seal viscous friction, 1500 N s/m.
      viscous_damping_n_s_m: 1500.0
      # Assumption: seal friction about 1.5 bar over the piston area (300 N).
      coulomb_friction_n: 300.0
      # Assumption: breakaway a third above sliding friction.
      breakaway_friction_n: 400.0
      # Assumption: 0.05 L/min across the piston at 100 bar.
      internal_leakage_m3_s_pa: 8.3e-14
      # Assumption: 20 cm3 of port and end volume per chamber.
      dead_volume_m3: 2.0e-5
      # Section 7.2.4: the pump sits behind the cab; assumption 5 m of 1/2 in hose per line.
      line_volume_a_m3: 6.3e-4
      line_volume_b_m3: 6.3e-4
      # Assumption: steel end stop contact; 0.1 mm deflection under the 110 kN of the relief pressure.
      end_stop_stiffness_n_m: 1.0e9
      end_stop_damping_n_s_m: 2.0e5
      # Section 7.1.3: potentiometric linear transducer (table 7.1).
      position_sensor: linear_transducer
