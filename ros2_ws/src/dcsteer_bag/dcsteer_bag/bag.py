"""Writes rosbag2 bags (storage "mcap", metadata version 9) without rclpy.

Layout, as ``ros2 bag record -s mcap`` makes it::

    <bag>/metadata.yaml
    <bag>/<bag name>_0.mcap     profile "ros2", schemas "ros2msg", channels "cdr"

Crash safety: chunks are closed when they reach ``chunk_size_bytes`` or when
``flush()`` is called (the recorder does so every flush interval), and
metadata.yaml is rewritten after every flush. After a SIGKILL or a power
cut the MCAP file holds every chunk closed so far and metadata.yaml the
counts of the last flush; :func:`repair` rewrites such a bag whole, and
:func:`repair_if_unclosed` is what every command that reads a bag calls first.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import yaml
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

#: libyaml's emitter where PyYAML was built with it (it is in the wheels), else the pure-Python one.
_SafeDumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)

ROSBAG2_VERSION = 9
COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}


_CDR_LE = b"\x00\x01"


def header_stamp_ns(cdr: bytes) -> int:
    """The header stamp of a serialized message whose first field is a std_msgs/Header."""
    if cdr[:2] != _CDR_LE:
        raise ValueError("only little-endian CDR is supported")
    sec, nanosec = struct.unpack_from("<iI", cdr, 4)
    return sec * 1_000_000_000 + nanosec


class BagError(OSError):
    """The bag cannot be written or read; the text names the path."""


@dataclass
class TopicInfo:
    """A topic of the bag: what rosbag2 keeps in metadata.yaml."""

    name: str
    type_name: str
    definition: str
    offered_qos: list[dict[str, Any]]
    type_hash: str = ""
    channel_id: int = 0
    message_count: int = 0


def qos_yaml(profiles: list[dict[str, Any]]) -> str:
    """offered_qos_profiles as rosbag2 (version 9) writes it into channel metadata."""
    return yaml.safe_dump(profiles, sort_keys=False, default_flow_style=False) if profiles else ""


@dataclass
class BagWriter:
    """One rosbag2 bag directory with one MCAP file."""

    directory: Path
    chunk_size_bytes: int = 1 << 20
    compression: str = "zstd"
    topics: dict[str, TopicInfo] = field(default_factory=dict)
    _schemas: dict[str, int] = field(default_factory=dict)
    _stream: IO[bytes] | None = None
    _writer: Writer | None = None
    _start_ns: int | None = None
    _end_ns: int = 0

    def __post_init__(self) -> None:
        self.directory = Path(self.directory)
        if self.compression not in COMPRESSION:
            raise ValueError(f"compression {self.compression!r} is not one of {', '.join(COMPRESSION)}")
        if self.directory.exists():
            raise BagError(f"bag directory {self.directory} exists already; choose another name")
        try:
            self.directory.mkdir(parents=True)
            self._stream = open(self.mcap_path, "wb")  # noqa: SIM115 (closed in close())
        except OSError as exc:
            raise BagError(f"cannot create bag {self.directory}: {exc.strerror}") from exc
        self._writer = Writer(self._stream, chunk_size=self.chunk_size_bytes, compression=COMPRESSION[self.compression])
        self._writer.start(profile="ros2", library="dcsteer recorder")
        self.write_metadata()

    @property
    def mcap_path(self) -> Path:
        """The bag's MCAP file."""
        return self.directory / f"{self.directory.name}_0.mcap"

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return sum(t.message_count for t in self.topics.values())

    def add_topic(self, topic: TopicInfo) -> None:
        """Register a topic (once) with its schema and QoS."""
        assert self._writer is not None
        if topic.name in self.topics:
            return
        if topic.type_name not in self._schemas:
            self._schemas[topic.type_name] = self._writer.register_schema(
                name=topic.type_name, encoding="ros2msg", data=topic.definition.encode()
            )
        topic.channel_id = self._writer.register_channel(
            topic=topic.name,
            message_encoding="cdr",
            schema_id=self._schemas[topic.type_name],
            metadata={"offered_qos_profiles": qos_yaml(topic.offered_qos), "topic_type_hash": topic.type_hash},
        )
        self.topics[topic.name] = topic

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int, sequence: int = 0) -> None:
        """Append one serialized message of a registered topic."""
        assert self._writer is not None
        info = self.topics[topic]
        try:
            self._writer.add_message(info.channel_id, log_time_ns, data, publish_time_ns, sequence & 0xFFFFFFFF)
        except OSError as exc:
            raise BagError(f"cannot write to {self.mcap_path}: {exc.strerror}") from exc
        info.message_count += 1
        self._start_ns = log_time_ns if self._start_ns is None else min(self._start_ns, log_time_ns)
        self._end_ns = max(self._end_ns, log_time_ns)

    def flush(self, fsync: bool = False) -> None:
        """Close the open chunk, write it out and refresh metadata.yaml."""
        assert self._writer is not None and self._stream is not None
        try:
            self._writer.flush()
            if fsync:
                os.fsync(self._stream.fileno())
        except OSError as exc:
            raise BagError(f"cannot write to {self.mcap_path}: {exc.strerror}") from exc
        self.write_metadata()

    def metadata(self) -> dict[str, Any]:
        """The rosbag2_bagfile_information of metadata.yaml (version 9)."""
        start = self._start_ns or 0
        duration = max(0, self._end_ns - start)
        return {
            "version": ROSBAG2_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self.message_count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type_name,
                        "serialization_format": "cdr",
                        "offered_qos_profiles": t.offered_qos,
                        "type_description_hash": t.type_hash,
                    },
                    "message_count": t.message_count,
                }
                for t in self.topics.values()
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.mcap_path.name],
            "files": [{
                "path": self.mcap_path.name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": self.message_count,
            }],
            "custom_data": {},
            "ros_distro": "jazzy",
        }

    def write_metadata(self) -> None:
        """Write metadata.yaml atomically (a crash leaves the old or the new one)."""
        # libyaml's emitter: the pure-Python one took 6 % of the recorder's main thread at a 0.5 s flush.
        text = yaml.dump({"rosbag2_bagfile_information": self.metadata()}, Dumper=_SafeDumper, sort_keys=False)
        temporary = self.directory / "metadata.yaml.tmp"
        try:
            temporary.write_text(text)
            temporary.replace(self.directory / "metadata.yaml")
        except OSError as exc:
            raise BagError(f"cannot write {self.directory / 'metadata.yaml'}: {exc.strerror}") from exc

    def close(self) -> None:
        """Finish the MCAP file (summary and index) and metadata.yaml."""
        if self._writer is None or self._stream is None:
            return
        try:
            self._writer.add_metadata(
                "rosbag2", {"serialized_metadata": yaml.safe_dump(self.metadata(), sort_keys=False)}
            )
            self._writer.finish()
            self._stream.close()
        except OSError as exc:
            raise BagError(f"cannot finish {self.mcap_path}: {exc.strerror}") from exc
        finally:
            self._writer = None
        self.write_metadata()


def mcap_file(bag: Path) -> Path:
    """The MCAP file of a bag directory (or the file itself)."""
    bag = Path(bag)
    if bag.is_file():
        return bag
    files = sorted(bag.glob("*.mcap"))
    if not files:
        raise BagError(f"{bag} holds no .mcap file")
    return files[0]


def iter_complete_records(path: Path) -> Iterator[tuple[Schema | None, Channel, Message]]:
    """Messages of an MCAP file, also of one cut short by a crash (up to its last whole chunk)."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    with open(path, "rb") as stream:
        try:
            for record in StreamReader(stream, skip_magic=False, emit_chunks=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    channel = channels[record.channel_id]
                    yield schemas.get(channel.schema_id), channel, record
        except Exception:
            return


def read_messages(bag: Path) -> Iterator[tuple[Schema | None, Channel, Message]]:
    """Messages of a finished bag in log-time order."""
    with open(mcap_file(bag), "rb") as stream:
        yield from make_reader(stream).iter_messages(log_time_order=True)


def message_counts(bag: Path) -> dict[str, int]:
    """Messages per topic, as the bag's metadata.yaml gives them."""
    info = yaml.safe_load((Path(bag) / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return {t["topic_metadata"]["name"]: int(t["message_count"]) for t in info["topics_with_message_count"]}


#: The MCAP magic that opens a file and, once its writer has finished it, closes it.
MCAP_MAGIC = b"\x89MCAP0\r\n"
#: The suffix of the file a repair keeps: the MCAP file as its recorder left it.
UNCLOSED_SUFFIX = ".unclosed"


def is_closed(bag: Path) -> bool:
    """True when the bag's MCAP file ends with its footer's magic: its writer finished it."""
    with open(mcap_file(bag), "rb") as stream:
        size = stream.seek(0, os.SEEK_END)
        if size < 2 * len(MCAP_MAGIC):
            return False
        stream.seek(-len(MCAP_MAGIC), os.SEEK_END)
        return stream.read() == MCAP_MAGIC


@dataclass(frozen=True)
class BagRepair:
    """What :func:`repair` did: the messages it kept, the time they span, and where the original is."""

    messages: int
    first_ns: int
    last_ns: int
    original: Path

    def describe(self, bag: Path) -> str:
        """One line for the user."""
        span = f", {(self.last_ns - self.first_ns) * 1e-9:.2f} s" if self.messages else ""
        return (f"bag {bag} was not closed (its recorder ended without finishing it); repaired: {self.messages} "
                f"messages kept{span}; the file as it was left is {self.original}")


def repair(bag: Path) -> BagRepair:
    """Rewrite a bag cut short by a crash into a complete one, in place; the original file is kept beside it
    (``<file>.unclosed``), as ``ros2 bag reindex`` would leave a bag readable by every reader."""
    bag = Path(bag)
    if not bag.exists():
        raise BagError(f"bag {bag} does not exist")
    if not bag.is_dir():
        raise BagError(f"{bag}: a repair rewrites a bag directory (metadata.yaml and its .mcap file), not a file")
    source = mcap_file(bag)
    records = list(iter_complete_records(source))
    qos_by_topic = {}
    metadata_path = bag / "metadata.yaml"
    if metadata_path.is_file():
        info = yaml.safe_load(metadata_path.read_text()).get("rosbag2_bagfile_information", {})
        for entry in info.get("topics_with_message_count", []):
            meta = entry["topic_metadata"]
            qos_by_topic[meta["name"]] = (meta.get("offered_qos_profiles") or [], meta.get("type_description_hash", ""))
    staging = bag.with_name(bag.name + ".repairing")
    writer = BagWriter(staging)
    for schema, channel, message in records:
        if channel.topic not in writer.topics:
            qos, type_hash = qos_by_topic.get(channel.topic, ([], ""))
            writer.add_topic(TopicInfo(
                channel.topic, schema.name if schema else "", schema.data.decode() if schema else "", qos, type_hash,
            ))
        writer.write(channel.topic, message.data, message.log_time, message.publish_time, message.sequence)
    writer.close()
    original = source.with_name(source.name + UNCLOSED_SUFFIX)
    source.replace(original)
    (staging / f"{staging.name}_0.mcap").replace(source)
    (staging / "metadata.yaml").write_text(
        (staging / "metadata.yaml").read_text().replace(f"{staging.name}_0.mcap", source.name)
    )
    (staging / "metadata.yaml").replace(bag / "metadata.yaml")
    staging.rmdir()
    times = [message.log_time for _, _, message in records]
    return BagRepair(len(records), min(times, default=0), max(times, default=0), original)


def repair_if_unclosed(bag: Path) -> str | None:
    """Repair the bag if its recorder did not close it; the line that says so, or None for a closed bag."""
    if is_closed(bag):
        return None
    return repair(bag).describe(bag)


@dataclass(frozen=True)
class TopicSummary:
    """One topic of a bag: its type and how many messages it holds."""

    topic: str
    msg_type: str
    messages: int


def summarize(bag: Path) -> tuple[bool, list[TopicSummary], int, int]:
    """(closed, the topics, first and last log time in ns) of a bag; an unclosed one read up to its last
    whole chunk."""
    closed = is_closed(bag)
    counts: dict[str, int] = {}
    types: dict[str, str] = {}
    first, last = 0, 0
    if closed:
        with open(mcap_file(bag), "rb") as stream:
            summary = make_reader(stream).get_summary()
        if summary is None or summary.statistics is None:
            raise BagError(f"{mcap_file(bag)} is closed but holds no statistics")
        for channel_id, channel in summary.channels.items():
            schema = summary.schemas.get(channel.schema_id)
            types[channel.topic] = schema.name if schema else ""
            counts[channel.topic] = counts.get(channel.topic, 0) + summary.statistics.channel_message_counts.get(
                channel_id, 0)
        first, last = summary.statistics.message_start_time, summary.statistics.message_end_time
    else:
        times = []
        for schema, channel, message in iter_complete_records(mcap_file(bag)):
            types[channel.topic] = schema.name if schema else ""
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            times.append(message.log_time)
        first, last = min(times, default=0), max(times, default=0)
    topics = [TopicSummary(topic, types[topic], counts[topic]) for topic in sorted(counts)]
    return closed, topics, first, last
