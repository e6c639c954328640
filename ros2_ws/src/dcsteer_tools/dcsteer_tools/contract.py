"""The control nodes a replay can run, and the steps a lockstep bag holds (topics: dcsteer_common.streams)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mcap.reader import make_reader

from dcsteer_common.streams import NODE_STREAMS, PER_STEP, PER_VEHICLE_PERIOD, STREAMS, streams_at
from dcsteer_tools.bag import header_stamp_ns, mcap_file


@dataclass(frozen=True)
class NodeIO:
    """A control node of the graph: package, executable and parameter file, input and output topics (absolute,
    as in a bag)."""

    package: str
    executable: str
    config: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]


def _node_io(name: str, package: str, config: str) -> NodeIO:
    """Node ``name``'s entry, its topics from dcsteer_common.streams."""
    streams = NODE_STREAMS[name]
    return NodeIO(package, name, f"package://{package}/config/{config}",
                  tuple(f"/{topic}" for _, topic in streams.inputs), tuple(f"/{topic}" for topic in streams.outputs))


CONTROL_NODES = {
    "handwheel_feedback": _node_io("handwheel_feedback", "dcsteer_control", "handwheel_feedback.yaml"),
    "steering_controller": _node_io("steering_controller", "dcsteer_control", "arc_controller.yaml"),
    "swash_plate_controller": _node_io("swash_plate_controller", "dcsteer_control", "swash_plate_controller.yaml"),
    "failsafe_supervisor": _node_io("failsafe_supervisor", "dcsteer_failsafe", "failsafe_supervisor.yaml"),
}


def replay_topics(nodes: list[str]) -> tuple[list[str], list[str]]:
    """Topics a replay through ``nodes`` feeds from the bag, and the topics the nodes answer with."""
    unknown = [n for n in nodes if n not in CONTROL_NODES]
    if unknown:
        raise ValueError(f"cannot replay through {', '.join(unknown)}; known: {', '.join(CONTROL_NODES)}")
    outputs = [t for n in nodes for t in CONTROL_NODES[n].outputs]
    feeds = sorted({t for n in nodes for t in CONTROL_NODES[n].inputs} - set(outputs))
    return feeds, outputs


#: Streams with one message a step (1 kHz) and one every vehicle period, as the lockstep graph sends them.
EVERY_STEP = tuple(f"/{topic}" for topic in streams_at(PER_STEP))
EVERY_TENTH_STEP = tuple(f"/{topic}" for topic in streams_at(PER_VEHICLE_PERIOD))


def missing_steps(bag: Path, steps: int, step_ns: int = 1_000_000, slow_period_steps: int = 10,
                  stopped: bool = False) -> int:
    """Steps 0..steps of the lockstep streams that the bag does not hold (each step once is enough).

    ``step_ns`` and ``slow_period_steps`` are the graph's ``graph.control_period_s`` and
    ``graph.vehicle_period_steps`` (1 ms and 10 in graph_lockstep.yaml). In a run that was ``stopped``
    (``steps`` from :func:`last_sensor_step`), a late stream is checked up to ``steps`` less its lag: the
    producer waits for its answer of step k only at k + the lag (``Stream.applied_late_steps``).
    """
    stamps: dict[str, set[int]] = {t: set() for t in (*EVERY_STEP, *EVERY_TENTH_STEP)}
    with open(mcap_file(bag), "rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(topics=list(stamps), log_time_order=False):
            stamps[channel.topic].add(header_stamp_ns(message.data) // step_ns)

    def through(topic: str) -> int:
        return steps - STREAMS[topic[1:]].applied_late_steps(slow_period_steps) if stopped else steps

    expected = {t: set(range(through(t) + 1)) for t in EVERY_STEP}
    expected.update({t: set(range(0, through(t) + 1, slow_period_steps)) for t in EVERY_TENTH_STEP})
    return sum(len(expected[t] - stamps[t]) for t in stamps)


def last_sensor_step(bag: Path, step_ns: int = 1_000_000) -> int | None:
    """The last step of the plant's sensors in the bag (None if there are none).

    The plant publishes the sensors of step k + 1 only once every command of
    step k is in (a late stream's: of step k less its lag), so in a whole bag the streams of every step
    before it are complete (:func:`missing_steps` with ``stopped``).
    """
    last = None
    with open(mcap_file(bag), "rb") as stream:
        for _, _, message in make_reader(stream).iter_messages(topics=["/actuator/state"], log_time_order=False):
            step = header_stamp_ns(message.data) // step_ns
            last = step if last is None else max(last, step)
    return last
