# Handwheel feedback for the linear cylinder of the truck tests (section 7.2):
# give it after handwheel_feedback.yaml; only the linkage and the acceleration differ.
handwheel_feedback:
  ros__parameters:
    # Half of the swash plate's 13.3 1/s times gamma at 600 rev/min on the
    # 2.0268e-3 m^2 piston (0.0888 m/s, arc_controller_linear.yaml): 1.18 m/s^2 / 2.
    acceleration_max_m_s2: 0.6
    linkage:
      # Section 7.2.3: the cylinder acts on the tie rod, no rotary output.
      rotary_output: false
      # dcsteer_plant config/actuator_linear.yaml: the 0.15 m steering arm.
      pitch_radius_m: 0.15
      # The cylinder drives the steering arm directly.
      linkage_ratio: 1.0
