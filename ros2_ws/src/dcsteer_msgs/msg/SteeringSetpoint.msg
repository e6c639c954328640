# What the steering actuator must do, from the handwheel feedback node (/steering/setpoint).
std_msgs/Header header
float64 position_m            # desired piston position, m, 0 at mid-stroke, positive steers left
float64 velocity_m_s          # desired piston velocity, m/s (feedforward for the controller)
float64 output_angle_rad      # desired rotary output angle of a single-rack actuator, rad
float64 road_wheel_angle_rad  # desired front road wheel angle, rad, positive left
float64 steering_ratio        # handwheel angle over road wheel angle in use, dimensionless
bool limited                  # true when the stroke or the pump's rate limit cut the request
