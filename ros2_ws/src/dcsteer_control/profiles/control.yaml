description: the three control nodes alone (lockstep), waiting for a plant or a lockstep player
on_node_exit: stop
nodes:
  - name: handwheel_feedback
    package: dcsteer_control
    executable: handwheel_feedback
    parameters:
      - package://dcsteer_common/config/graph_lockstep.yaml
      - package://dcsteer_common/config/limits_single_rack.yaml
      - package://dcsteer_control/config/handwheel_feedback.yaml
  - name: steering_controller
    package: dcsteer_control
    executable: steering_controller
    parameters:
      - package://dcsteer_common/config/graph_lockstep.yaml
      - package://dcsteer_common/config/limits_single_rack.yaml
      - package://dcsteer_control/config/arc_controller.yaml
  - name: swash_plate_controller
    package: dcsteer_control
    executable: swash_plate_controller
    parameters:
      - package://dcsteer_common/config/graph_lockstep.yaml
      - package://dcsteer_common/config/limits_single_rack.yaml
      - package://dcsteer_control/config/swash_plate_controller.yaml
