"""The QoS of each kind of stream, in one place so that every node agrees."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from dcsteer_common.streams import COMMAND, SENSOR, STATUS

#: Reliable delivery holds only within the writer's history: a sample lost in transport is
#: resent from it. 10,000 samples are 10 s at 1 kHz, room for a recorder stalled by a loaded
#: machine (measured: depth 100 lost 2 of 20,000 messages at the graph's full rate; depth 1000
#: lost 482 steps, in bursts of about 50, of a 120 s composed run beside the test suite).
#: Control loops read the newest sample of the step they wait for, so depth adds no delay.
STREAM_DEPTH = 10000

#: Sensor streams (actuator, pump, vehicle, handwheel): reliable, keep last STREAM_DEPTH.
SENSOR_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
#: Command streams (setpoint, swash plate, valve, rear axle): reliable, keep last STREAM_DEPTH.
COMMAND_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
#: Status (fail-safe mode): the last value reaches late joiners (a reader that wants only it keeps depth 1);
#: the writer keeps STREAM_DEPTH so a recorder stalled past the next status still gets this one
#: (depth 1 lost one 10 Hz status of a run beside the test suite).
STATUS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
#: The QoS of each role of a graph stream (dcsteer_common.streams).
QOS_OF_ROLE = {SENSOR: SENSOR_QOS, COMMAND: COMMAND_QOS, STATUS: STATUS_QOS}
#: /diagnostics, as diagnostic_aggregator expects it.
DIAGNOSTICS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
#: /clock in lockstep: every tick matters, so reliable, as deep as the streams.
CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def latest_only(qos: QoSProfile) -> QoSProfile:
    """``qos`` keeping only the newest message: what a control input wants in real time, where a reader that
    fell behind must skip to the present (as ros2_control's real-time buffers do), not work off a backlog of
    up to STREAM_DEPTH stale messages."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=qos.reliability,
                      durability=qos.durability)
