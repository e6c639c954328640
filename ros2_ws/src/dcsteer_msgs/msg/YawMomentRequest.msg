# Yaw moment requested from differential braking (/brake/yaw_request), section 6.3.
std_msgs/Header header
float64 yaw_moment_nm         # requested yaw moment about the vertical axis, N m, positive left
bool active                   # false: no differential braking
