# Desired swash-plate angle of the DC pump (/pump/swash_plate_command).
std_msgs/Header header
float64 beta                  # normalized swash-plate angle, -1..1 (1 = full displacement, flow to chamber A)
