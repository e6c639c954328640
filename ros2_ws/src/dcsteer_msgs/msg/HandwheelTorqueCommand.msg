# Synthetic steering feel for the tactile device (/handwheel/torque_command).
std_msgs/Header header
float64 torque_nm       # torque the device applies to the rim, N m, saturated to the device limit
bool saturated          # true when the feel torque was cut to the device limit
