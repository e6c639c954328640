# A fail-safe sweep (scripts/dcsteer sweep, dcsteer_bench/failsafe_sweep.py): drives with a lost front,
# each run under every fallback. The ranges are those of bench failsafe's lane keeping and lane changes.
kind: failsafe
seed: 3
drives: 50
manoeuvres: [lane_keep, lane_keep_curve, double_lane_change]
# The front losses of bench failsafe's fault matrix that leave the front to the fallback.
faults: [pump_loss, "hose_burst:a", swash_plate_stuck, "sensor_stuck:piston_position"]
fallbacks: [rear_axle, clutch, braking]
# 10-25 m/s: the fallbacks' speeds in the dissertation's tests (figures 6.10-6.14).
speed_m_s: [10, 25]
fault_at_s: [1, 4]
duration_s: 12
