"""The control nodes a replay can run, and the steps a lockstep bag holds (topics: dcsteer_common.streams)."""

from __future__ import annotations

from pathlib import Path

from mcap.reader import make_reader

from dcsteer_bag.bag import header_stamp_ns, mcap_file
from dcsteer_common.streams import NODE_STREAMS, PER_STEP, PER_VEHICLE_PERIOD, STREAMS, step_order, streams_at

#: The control nodes a replay can run through: every stepped node but the plant, whose name is its executable
#: (:data:`dcsteer_common.node_launch.NODE_LAUNCHES`), in the order a step computes them.
REPLAYABLE_NODES = step_order()[1:]


def replay_topics(nodes: list[str]) -> tuple[list[str], list[str]]:
    """Topics (absolute, as in a bag) a replay through ``nodes`` feeds from the bag, and the topics the nodes
    answer with."""
    unknown = [n for n in nodes if n not in REPLAYABLE_NODES]
    if unknown:
        raise ValueError(f"cannot replay through {', '.join(unknown)}; known: {', '.join(REPLAYABLE_NODES)}")
    outputs = [f"/{t}" for n in nodes for t in NODE_STREAMS[n].outputs]
    feeds = sorted({f"/{t}" for n in nodes for _, t in NODE_STREAMS[n].inputs} - set(outputs))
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
