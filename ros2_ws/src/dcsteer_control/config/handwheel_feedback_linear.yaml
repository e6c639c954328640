# Handwheel feedback for the linear cylinder of the truck tests (section 7.2):
# give it after handwheel_feedback.yaml; only the linkage differs.
handwheel_feedback:
  ros__parameters:
    linkage:
      # Section 7.2.3: the cylinder acts on the tie rod, no rotary output.
      rotary_output: false
      # dcsteer_plant config/actuator_linear.yaml: the 0.15 m steering arm.
      pitch_radius_m: 0.15
      # The cylinder drives the steering arm directly.
      linkage_ratio: 1.0
