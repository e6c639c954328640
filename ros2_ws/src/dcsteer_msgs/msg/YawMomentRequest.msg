# The fail-safe supervisor's requests to the brake controller (/brake/yaw_request): a yaw moment
# from differential braking (section 6.3) and, in SAFE_STOP, a deceleration to a stand.
std_msgs/Header header
float64 yaw_moment_nm         # requested yaw moment about the vertical axis, N m, positive left
bool active                   # false: no differential braking
float64 deceleration_m_s2     # requested deceleration of the service brakes, m/s^2; 0: none
