# Speed of the charge pump's electric drive (/pump/charge_pump_command).
std_msgs/Header header
float64 speed_rpm             # charge pump shaft speed, rev/min, >= 0
