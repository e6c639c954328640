"""``scripts/dcsteer replay BAG --through NODE...``: recorded inputs through fresh controllers.

Starts the chosen control nodes with the parameters of the run that made
the bag (its profile.yaml and run_parameters.yaml, when the bag lies in a
run directory) plus any ``--set node.param=value``, feeds them the bag's
inputs with the lockstep player, records their new outputs, and compares
them with the recorded ones step by step.
"""

from __future__ import annotations

import math
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from dcsteer_bag.bag import header_stamp_ns, mcap_file
from dcsteer_bag.contract import replay_topics
from dcsteer_bringup.run_profile import apply_settings, launch_run, write_run_profile
from dcsteer_bringup.sim import profile_entry


@dataclass
class TopicComparison:
    """How the replayed outputs of one topic compare with the recorded ones."""

    steps: int = 0
    identical: int = 0
    missing: int = 0
    largest_difference: float = 0.0
    largest_field: str = ""


#: Wall time a replayed node and the player wait for a step's inputs and answers before they go on without them:
#: far above any stall of a loaded machine (a replay beside a test suite differed after a 2 s one).
REPLAY_TIMEOUT_S = 30.0

def _outputs(bag: Path, topics: list[str]) -> dict[str, dict[int, bytes]]:
    """The first message of each step of each topic."""
    by_topic: dict[str, dict[int, bytes]] = defaultdict(dict)
    with open(mcap_file(bag), "rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(topics=topics):
            by_topic[channel.topic].setdefault(header_stamp_ns(message.data), message.data)
    return by_topic


def _numbers(msg: Any, prefix: str = "") -> dict[str, float]:
    values: dict[str, float] = {}
    for name in getattr(msg, "__slots__", []):
        value = getattr(msg, name)
        if isinstance(value, (bool, int, float)):
            values[prefix + name] = float(value)
        elif hasattr(value, "__slots__") and name != "header":
            values.update(_numbers(value, f"{prefix}{name}."))
    return values


def compare(recorded: Path, replayed: Path, topics: list[str]) -> dict[str, TopicComparison]:
    """Step-by-step comparison of ``topics`` between two bags."""
    old, new = _outputs(recorded, topics), _outputs(replayed, topics)
    decoders: dict[str, Any] = {}
    with open(mcap_file(recorded), "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None
        factory = DecoderFactory()
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            decoders[channel.topic] = factory.decoder_for("cdr", schema)
    result = {}
    for topic in topics:
        comparison = TopicComparison()
        for stamp, data in old.get(topic, {}).items():
            comparison.steps += 1
            other = new.get(topic, {}).get(stamp)
            if other is None:
                comparison.missing += 1
            elif other == data:
                comparison.identical += 1
            else:
                decode = decoders[topic]
                a, b = _numbers(decode(data)), _numbers(decode(other))
                for field, value in a.items():
                    difference = abs(value - b.get(field, math.nan))
                    if not difference <= comparison.largest_difference:
                        comparison.largest_difference, comparison.largest_field = difference, field
        result[topic] = comparison
    return result


def replay_through(bag: Path, nodes: list[str], overrides: list[str], out: Path | None) -> int:
    """Run the replay, print the comparison; exit code 0 when it ran (identical or not)."""
    feeds, outputs = replay_topics(nodes)
    run_dir = (out or bag.parent / f"replay-{time.strftime('%Y%m%d-%H%M%S')}").resolve()
    original_profile = bag.parent / "profile.yaml"
    original: dict[str, dict[str, Any]] = {}
    if original_profile.is_file():
        original = {n["name"]: n for n in yaml.safe_load(original_profile.read_text())["nodes"]}
    run_parameters: dict[str, dict[str, Any]] = defaultdict(dict)
    apply_settings(run_parameters, overrides, nodes)
    entries = []
    for name in nodes:
        # Nothing of a replay is dead: a stall of the machine must not pass for a lost input (unless --set).
        run_parameters[name].setdefault("graph", {}).setdefault("command_timeout_s", REPLAY_TIMEOUT_S)
        # A bag without its profile: the single rack's files, the default actuator.
        default = profile_entry(name, "lockstep", "single_rack")
        entries.append({k: v for k, v in original.get(name, default).items() if k in default})
    run_parameters["lockstep_player"] = {
        "bag_path": str(bag), "feed_topics": ",".join(feeds), "await_topics": ",".join(outputs),
        "answer_timeout_s": REPLAY_TIMEOUT_S, "startup_timeout_s": 60.0,
    }
    run_parameters["recorder"] = {"bag_path": str(run_dir / "bag"), "include_regex": "|".join(
        f"^{t}$" for t in [*feeds, *outputs])}
    entries.append({"name": "lockstep_player", "package": "dcsteer_bag", "executable": "lockstep_player",
                    "parameters": ["package://dcsteer_common/config/graph_lockstep.yaml"]})
    entries.append({"name": "recorder", "package": "dcsteer_bag", "executable": "recorder",
                    "parameters": ["package://dcsteer_bag/config/recorder.yaml"], "stop_last": True})
    profile = write_run_profile(run_dir, entries, dict(run_parameters), f"replay of {bag} through {nodes}")
    code = launch_run(profile)
    if code != 0 or not (run_dir / "bag" / "metadata.yaml").exists():
        return code or 1
    print(f"{'topic':32s} {'steps':>7s} {'identical':>9s} {'missing':>7s}  largest difference")
    for topic, c in compare(bag, run_dir / "bag", outputs).items():
        print(f"{topic:32s} {c.steps:7d} {c.identical:9d} {c.missing:7d}  "
              f"{c.largest_difference:.6g} {c.largest_field}".rstrip())
    print(f"dcsteer replay: new bag {run_dir / 'bag'}")
    return 0
