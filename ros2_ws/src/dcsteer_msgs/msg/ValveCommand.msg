# Voltage to the proportional valve of the swash-plate control system (/pump/valve_command).
std_msgs/Header header
float64 voltage_v             # valve input voltage, V, -10..10
