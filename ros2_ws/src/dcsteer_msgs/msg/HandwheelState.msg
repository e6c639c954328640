# The driver's handwheel as the tactile device measures it (/handwheel/state).
std_msgs/Header header
float64 angle_rad       # handwheel angle, rad, positive counter-clockwise (left turn)
float64 rate_rad_s      # handwheel angular rate, rad/s
float64 torque_nm       # torque the driver applies to the rim, N m
