"""The steps a lockstep bag must hold, checked on bags written here."""

from __future__ import annotations

from pathlib import Path

from rclpy.serialization import serialize_message

from dcsteer_bag.bag import BagWriter, TopicInfo
from dcsteer_bag.contract import EVERY_STEP, EVERY_TENTH_STEP, last_sensor_step, missing_steps
from dcsteer_bag.msgdef import full_definition
from dcsteer_common.step_inputs import to_time_msg
from dcsteer_common.streams import STREAMS

VEHICLE_PERIOD_STEPS = 10


def _bag(path: Path, last_step: int) -> Path:
    """A bag as a lockstep run stopped after the plant sent the sensors of ``last_step``: every stream up to
    the step before, the sensors of ``last_step`` too, and a late stream only up to its lag before that."""
    writer = BagWriter(path)
    for topic in (*EVERY_STEP, *EVERY_TENTH_STEP):
        stream = STREAMS[topic[1:]]
        type_name = f"dcsteer_msgs/msg/{stream.msg_type.__name__}"
        writer.add_topic(TopicInfo(topic, type_name, full_definition(type_name), []))
        period = stream.period_steps(VEHICLE_PERIOD_STEPS)
        through = last_step if stream.role == "sensor" else last_step - 1
        through -= stream.applied_late_steps(VEHICLE_PERIOD_STEPS)
        for step in range(0, through + 1, period):
            msg = stream.msg_type()
            msg.header.stamp = to_time_msg(step * 1_000_000)
            writer.write(topic, serialize_message(msg), step * 1_000_000, step * 1_000_000)
    writer.close()
    return path


def test_a_stopped_run_is_whole_when_its_late_streams_reach_their_lag_before_its_last_step(tmp_path: Path) -> None:
    bag = _bag(tmp_path / "bag", 2221)
    last = last_sensor_step(bag)
    assert last == 2221
    late = [t for t in EVERY_TENTH_STEP if STREAMS[t[1:]].applied_late_steps(VEHICLE_PERIOD_STEPS)]
    assert late, "the supervisor's commands are late streams"
    assert missing_steps(bag, last - 1, stopped=True) == 0
    # Judged as a run that reached its end, the late streams lack their last vehicle step.
    assert missing_steps(bag, last - 1) == len(late)

