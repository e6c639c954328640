# The DC pump as its sensors report it (/pump/state).
std_msgs/Header header
float64 beta                  # measured normalized swash-plate angle, -1..1 (potentiometer)
float64 shaft_speed_rpm       # pump shaft speed, rev/min
float64 charge_pressure_pa    # charge (low side) pressure, Pa absolute
