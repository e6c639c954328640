"""bench realtime's fail-safe verdict: the front handed over during the drive, not as the graph stops."""

from __future__ import annotations

from pathlib import Path

import pytest
from rclpy.serialization import serialize_message

from dcsteer_bag.bag import BagWriter, TopicInfo
from dcsteer_bag.msgdef import full_definition
from dcsteer_bringup.bench_realtime import front_lost
from dcsteer_common.step_inputs import to_time_msg
from dcsteer_msgs.msg import ActuatorState, FailSafeStatus


def _bag(path: Path, modes: list[tuple[float, int]], readings_until_s: float | None) -> Path:
    writer = BagWriter(path)
    for topic, type_name in (("/failsafe/status", "dcsteer_msgs/msg/FailSafeStatus"),
                             ("/actuator/state", "dcsteer_msgs/msg/ActuatorState")):
        writer.add_topic(TopicInfo(topic, type_name, full_definition(type_name), []))
    records = [(t, "/failsafe/status", FailSafeStatus(mode=mode, mode_name="x", reason=f"at {t:g}"))
               for t, mode in modes]
    if readings_until_s is not None:
        records += [(k * 0.01, "/actuator/state", ActuatorState())
                    for k in range(round(readings_until_s / 0.01) + 1)]
    for t, topic, msg in sorted(records, key=lambda r: r[0]):
        msg.header.stamp = to_time_msg(round((100.0 + t) * 1e9))
        writer.write(topic, serialize_message(msg), round((100.0 + t) * 1e9), round((100.0 + t) * 1e9))
    writer.close()
    return path


@pytest.mark.parametrize(("readings_until_s", "lost_at_s"), [(3.0, 2.05), (2.0, None), (None, 2.05)])
def test_the_front_counts_as_lost_only_while_the_truck_still_reads_its_sensors(
        tmp_path: Path, readings_until_s: float | None, lost_at_s: float | None) -> None:
    """Readings until 3 s: the loss at 2.55 s counts; until 2 s: it came after the drive; none at all (a bag
    without the truck): every status counts, as in the report."""
    modes = [(0.5, FailSafeStatus.NORMAL), (1.0, FailSafeStatus.DEGRADED), (2.55, FailSafeStatus.CLUTCH)]
    lost, why = front_lost(_bag(tmp_path / "bag", modes, readings_until_s))
    assert lost == (None if lost_at_s is None else pytest.approx(lost_at_s, abs=1e-9))
    assert why == ("" if lost_at_s is None else "at 2.55")
