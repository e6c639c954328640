# Engages the mechanical steering path (/clutch/command), section 6.1.
std_msgs/Header header
bool engaged                  # true: handwheel drives the steering gear mechanically
