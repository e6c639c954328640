# The rear-axle steering actuator (/rear_axle/state).
std_msgs/Header header
float64 angle_rad             # measured rear wheel angle, rad, positive left
bool available                # false when the actuator reports a fault or no power
