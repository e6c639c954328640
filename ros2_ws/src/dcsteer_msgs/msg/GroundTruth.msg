# The simulated truck's true state, for evaluation only (/sim/ground_truth).
std_msgs/Header header
float64 x_m                   # world position of the centre of gravity, m (east)
float64 y_m                   # world position of the centre of gravity, m (north)
float64 heading_rad           # yaw angle, rad, counter-clockwise from the x axis
float64 speed_m_s             # longitudinal speed, m/s
float64 lateral_velocity_m_s  # lateral velocity at the centre of gravity, m/s, positive left
float64 yaw_rate_rad_s        # yaw rate, rad/s
float64 front_wheel_angle_rad # true front road wheel angle, rad
float64 rear_wheel_angle_rad  # true rear road wheel angle, rad
float64 piston_position_m     # true piston position, m
float64 piston_velocity_m_s   # true piston velocity, m/s
float64 beta                  # true normalized swash-plate angle, -1..1
float64 pressure_a_pa         # true chamber A pressure, Pa absolute
float64 pressure_b_pa         # true chamber B pressure, Pa absolute
