# Switches a fault of the simulated truck on or off (/sim/fault).
std_msgs/Header header
string PUMP_LOSS = "pump_loss"                 # pump speed to zero
string SWASH_PLATE_STUCK = "swash_plate_stuck" # swash plate holds its angle
string VALVE_STUCK = "valve_stuck"             # proportional valve spool holds its position
string HOSE_BURST = "hose_burst"               # target "a" or "b": chamber pressure to tank
string SENSOR_STUCK = "sensor_stuck"           # target names the sensor; holds its last reading
string SENSOR_DRIFT = "sensor_drift"           # magnitude: drift rate, sensor unit per second
string SENSOR_NOISE = "sensor_noise"           # magnitude: extra noise standard deviation, sensor unit
string SENSOR_DROPOUT = "sensor_dropout"       # the sensor stops publishing
string REAR_ACTUATOR_UNAVAILABLE = "rear_actuator_unavailable"
string kind                   # one of the constants above
string target                 # what the fault acts on, e.g. "piston_position", "a"; empty if none
float64 magnitude             # size of the fault in the unit its kind names; 0 if none
bool active                   # true switches the fault on, false clears it
