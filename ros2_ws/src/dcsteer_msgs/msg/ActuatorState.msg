# The steering cylinder as its sensors report it (/actuator/state).
std_msgs/Header header
float64 position_m            # piston position, m, 0 at mid-stroke, positive steers left
float64 velocity_m_s          # piston velocity, m/s
float64 output_angle_rad      # rotary output angle of a single-rack actuator, rad (0 for a linear cylinder)
float64 road_wheel_angle_rad  # front road wheel angle, rad, positive left
float64 pressure_a_pa         # chamber A pressure, Pa absolute
float64 pressure_b_pa         # chamber B pressure, Pa absolute
