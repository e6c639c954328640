# The truck's motion as its CAN bus reports it (/vehicle/state).
std_msgs/Header header
float64 speed_m_s             # longitudinal speed, m/s, >= 0
float64 yaw_rate_rad_s        # yaw rate, rad/s, positive counter-clockwise (REP 103)
float64 lateral_accel_m_s2    # lateral acceleration, m/s^2, positive left
float64 front_wheel_angle_rad # front road wheel angle, rad, positive left
float64 rear_wheel_angle_rad  # rear (third axle) road wheel angle, rad, positive left
