"""The graph's one description of its streams: closed, consistent with the CAN frames, the bag check and the
nodes that are built from it."""

from __future__ import annotations

from collections import Counter

import pytest

from dcsteer_bag.contract import EVERY_STEP, EVERY_TENTH_STEP, replay_topics
from dcsteer_common.streams import (
    NODE_STREAMS,
    ON_CHANGE,
    PER_STEP,
    PER_VEHICLE_PERIOD,
    STREAMS,
    TRUCK_COMMANDS,
    TRUCK_SENSORS,
    pacing_input,
    step_order,
    streams_at,
)
from dcsteer_plant.can_codec import STEERING_TO_TRUCK, TRUCK_TO_STEERING


def test_every_stream_has_one_writer_and_every_input_a_stream() -> None:
    writers = Counter(topic for node in NODE_STREAMS.values() for topic in node.outputs)
    assert writers == Counter(STREAMS.keys()), "each stream is written by exactly one node"
    read = {topic for node in NODE_STREAMS.values() for _, topic in node.inputs}
    assert read <= set(STREAMS)
    # Every stream but the truth and the status (which the recorder and the report read) steers something.
    assert set(STREAMS) - read == {"sim/ground_truth", "failsafe/status"}
    for name, node in NODE_STREAMS.items():
        names = [n for n, _ in node.inputs]
        assert len(set(names)) == len(names), name


def test_the_truck_sides_are_the_can_frames() -> None:
    """The CAN bridge stands in for the plant: its frame groups carry exactly the truck's sensors and commands."""
    assert tuple(g.topic for g in TRUCK_TO_STEERING) == TRUCK_SENSORS
    assert tuple(g.topic for g in STEERING_TO_TRUCK) == tuple(topic for _, topic in TRUCK_COMMANDS)


def test_rates_give_the_bag_check_and_the_lockstep_periods() -> None:
    assert set(EVERY_STEP) | set(EVERY_TENTH_STEP) == {f"/{t}" for t in STREAMS if STREAMS[t].rate != ON_CHANGE}
    assert "/vehicle/state" in EVERY_TENTH_STEP and "/pump/valve_command" in EVERY_STEP
    assert STREAMS["vehicle/state"].period_steps(10) == 10
    assert STREAMS["pump/state"].period_steps(10) == 1
    with pytest.raises(ValueError, match="/failsafe/status comes on change"):
        STREAMS["failsafe/status"].period_steps(10)
    assert set(streams_at(PER_STEP)).isdisjoint(streams_at(PER_VEHICLE_PERIOD))


def test_a_replay_feeds_what_the_nodes_read_and_awaits_what_they_write() -> None:
    feeds, outputs = replay_topics(["steering_controller", "swash_plate_controller"])
    assert feeds == ["/actuator/state", "/pump/state", "/steering/setpoint"]
    assert outputs == ["/pump/swash_plate_command", "/steering/controller_state", "/pump/valve_command",
                       "/pump/charge_pump_command"]
    assert "/pump/valve_command" in replay_topics(["failsafe_supervisor"])[0]
    with pytest.raises(ValueError, match="cannot replay through plant; known: handwheel_feedback, "):
        replay_topics(["plant"])


def test_the_architecture_page_shows_the_streams_as_they_are() -> None:
    """docs/architecture.md's topic table names each stream's type, writer and rate as streams.py does."""
    from pathlib import Path

    page = (Path(__file__).parents[2] / "docs/architecture.md").read_text()
    rows = {cells[0].strip("/"): cells for line in page.splitlines() if line.startswith("| /")
            for cells in [[c.strip() for c in line.strip("|").split("|")]]}
    rate_words = {PER_STEP: "1 kHz", PER_VEHICLE_PERIOD: "100 Hz", ON_CHANGE: "on change"}
    for topic, stream in STREAMS.items():
        _, msg_type, writer, readers, rate = rows[topic]
        assert msg_type == f"dcsteer_msgs/{stream.msg_type.__name__}", topic
        assert rate.startswith(rate_words[stream.rate]), (topic, rate)
        (node,) = [name for name, io in NODE_STREAMS.items() if topic in io.outputs]
        assert node in writer, (topic, writer)
        for name, io in NODE_STREAMS.items():
            if name != "plant" and topic in {t for _, t in io.inputs}:
                assert name in readers, (topic, name, readers)


def test_a_step_computes_each_node_after_the_nodes_whose_outputs_it_reads() -> None:
    order = step_order()
    assert order == ("plant", "handwheel_feedback", "steering_controller", "swash_plate_controller",
                     "failsafe_supervisor")
    writer = {topic: name for name, node in NODE_STREAMS.items() for topic in node.outputs}
    for position, name in enumerate(order[1:], start=1):
        assert all(order.index(writer[topic]) < position for _, topic in NODE_STREAMS[name].inputs), name


def test_a_stream_is_due_at_the_steps_of_its_rate_and_an_on_change_one_at_none_in_particular() -> None:
    assert [s for s in range(25) if STREAMS["vehicle/state"].due_at(s, 10)] == [0, 10, 20]
    assert all(STREAMS["actuator/state"].due_at(s, 10) for s in range(25))
    with pytest.raises(ValueError, match="/failsafe/status comes on change"):
        STREAMS["failsafe/status"].due_at(0, 10)


def test_each_node_is_paced_by_an_every_step_input_of_the_node_a_step_computes_last() -> None:
    order = step_order()
    producer = {topic: name for name, io in NODE_STREAMS.items() for topic in io.outputs}
    for node, io in NODE_STREAMS.items():
        pacing = pacing_input(node)
        topic = dict(io.inputs)[pacing]
        assert STREAMS[topic].rate == PER_STEP, node
        every_step = [t for _, t in io.inputs if STREAMS[t].rate == PER_STEP]
        assert all(order.index(producer[t]) <= order.index(producer[topic]) for t in every_step), node
    # The supervisor computes once the step's valve command is in, not on the controller state before it.
    assert pacing_input("failsafe_supervisor") == "valve"


def test_the_pacing_input_of_a_node_that_is_none_of_the_graphs_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match="node 'nobody' is none of the graph's \\(plant, "):
        pacing_input("nobody")
