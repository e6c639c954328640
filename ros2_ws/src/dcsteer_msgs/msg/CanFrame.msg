# A raw CAN frame as the bridge sent or received it (/can/rx, /can/tx), for the record.
std_msgs/Header header
uint32 id                     # arbitration id, 11 or 29 bits
bool is_extended              # true for a 29-bit (J1939) identifier
bool is_error                 # true for an error frame
uint8[<=64] data              # payload, at most 8 bytes for classic CAN, 64 for CAN FD
