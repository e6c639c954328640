# Steering command for the rear (third) axle from the fail-safe supervisor (/rear_axle/command).
std_msgs/Header header
float64 angle_rad             # commanded rear wheel angle, rad, positive left
float64 feedforward_rad       # feedforward part (eq. 6.16 or 6.24), rad
float64 feedback_rad          # yaw-rate feedback part (eq. 6.26), rad
bool active                   # false: the rear axle is held straight
