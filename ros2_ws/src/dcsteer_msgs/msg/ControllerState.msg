# Internals of the steering position controller (/steering/controller_state).
std_msgs/Header header
string ARC2 = "arc2"
string ARC1 = "arc1"
string PID = "pid"
string controller             # one of the constants above
float64 position_desired_m    # desired piston position used this step, m
float64 position_measured_m   # measured piston position used this step, m
float64 tracking_error_m      # measured minus desired piston position, m
float64 beta_feedforward      # model-compensation part of the command (beta_a), normalized -1..1
float64 beta_feedback         # robust feedback part of the command (beta_s), normalized
float64 beta_command          # command sent after saturation, normalized -1..1
string[] parameter_names      # names of the adapted parameters, e.g. "eta_1"
float64[] parameter_estimates # their current estimates, units as named in parameter_names
bool saturated                # true when beta hit its limit (adaptation frozen)
bool inputs_valid             # false when an input was missing, stale or not finite
