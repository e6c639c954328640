# Handwheel feedback: piston setpoint and synthetic steering feel
# (dcsteer_control.handwheel_feedback). Stroke, road wheel, piston rate and
# device torque limits come from dcsteer_common's limits file.
handwheel_feedback:
  ros__parameters:
    # Assumption: 3 turns lock to lock (2 x 45 deg of road wheel) when
    # parking, against 5.5 for the FL60's conventional gear (about 22:1),
    # section 3 / 7.2: "fewer turns lock to lock" at low speed.
    steering_ratio_parking: 12.0
    # Assumption: 26:1 at highway speed, above the conventional 22:1, so the
    # +-10 deg of handwheel of lane keeping (section 5.2.1) is under 0.4 deg
    # of road wheel and over-corrections are damped.
    steering_ratio_highway: 26.0
    # Half of what the swash plate delivers at idle, so the steering law keeps
    # the other half for feedback: its slew 2 / 0.150 s = 13.3 1/s (appendix A.2,
    # swash_plate_controller.yaml) times gamma at 600 rev/min, 18 cm^3 x 10 rev/s
    # / 5.3587e-3 m^2 = 0.0336 m/s (arc_controller.yaml), is 0.45 m/s^2.
    acceleration_max_m_s2: 0.22
    # Assumption: 1 rad/s (time constant 1 s): the 0.05 m/s of wheel-speed noise,
    # held for 100 ms (fl60_truck.yaml), shrinks to about 0.011 m/s and comes out
    # smooth; a truck gains well under 1 m/s in that second, a small ratio lag.
    speed_filter_cutoff_rad_s: 1.0
    schedule:
      # Assumption: parking manoeuvres, walking pace and below.
      speed_parking_m_s: 2.0
      # Assumption: from 90 km/h the truck is on the highway.
      speed_highway_m_s: 25.0
    linkage:
      # Section 7.1.1: the single-rack cylinder (ZF RCS40) with a rotary output.
      rotary_output: true
      # The single rack's sector pitch radius, as the truck has it (dcsteer_plant
      # config/actuator_single_rack.yaml): the 75 mm of travel turn the Pitman arm
      # +/-47 deg. (Until 2026-12-12 this file assumed 90 deg for the 75 mm, 0.0477 m,
      # so the wheels turned 4.4 % more than the setpoint's road wheel angle.)
      pitch_radius_m: 0.0457
      # Assumption: pitman arm and steering arm of equal length, so the road
      # wheel turns with the output shaft (eq. 4.14, R_link = 1).
      linkage_ratio: 1.0
    feel:
      # Assumption: light when parking, 0.25 N m/rad: 2.4 N m at 1.5 turns.
      stiffness_parking_nm_rad: 0.25
      # Assumption: firm on-centre feel at speed, 4 N m/rad: 0.7 N m at 10 deg.
      stiffness_highway_nm_rad: 4.0
      # Assumption: 0.05 N m s/rad parking, enough to stop the wheel spinning back.
      damping_parking_nm_s_rad: 0.05
      # Assumption: 0.3 N m s/rad at speed against handwheel oscillation.
      damping_highway_nm_s_rad: 0.3
      # Assumption: 0.3 N m of friction, a conventional column's feel.
      friction_nm: 0.3
      # Assumption: friction builds over 0.05 rad/s (smooth, no chatter at rest).
      friction_rate_rad_s: 0.05
      # Assumption: a hard stop, 40 N m/rad: the 10 N m device limit
      # (limits file) 14 deg past the end of travel.
      end_stop_stiffness_nm_rad: 40.0
      # Assumption: 0.2 N m/MPa: a 150 bar dry park gives 3 N m.
      road_feel_gain_nm_mpa: 0.2
      # Assumption: road feel never more than 3 N m, so it cannot hide the
      # centring and end-stop torques.
      road_feel_max_nm: 3.0
      # Assumption: 30 rad/s (5 Hz): keeps tyre forces, drops pump ripple.
      road_feel_cutoff_rad_s: 30.0
