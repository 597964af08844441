"""Writing a rosbag2 bag: ``<dir>/<name>_0.mcap`` (MCAP, profile ros2) and ``metadata.yaml``.

The MCAP file is written with the ``mcap`` library the way rosbag2_storage_mcap does: one
schema per type (``pkg/msg/Type``, encoding ``ros2msg``, the concatenated definition), one
channel per topic (encoding ``cdr``, metadata ``offered_qos_profiles`` and
``topic_type_hash``), uncompressed chunks with message indexes, and at the end a ``rosbag2``
metadata record with the serialized metadata. metadata.yaml (version 9) is written last,
atomically. Chunks go to the file as soon as they are full or :meth:`BagWriter.flush` is
called, so a killed writer loses at most the chunk in memory (see :mod:`colcos_bag.recover`).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TypedDict, cast

import yaml
from mcap.writer import CompressionType, Writer

from colcos_bag import definitions
from colcos_bag.errors import BagError
from colcos_bag.metadata_qos import dump_profiles
from colcos_interfaces_py.qos import Qos, QosMapping

VERSION = 9
ROS_DISTRO = "jazzy"
STORAGE = "mcap"
PROFILE = "ros2"
LIBRARY = "colcos-bag (mcap python)"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
DEFAULT_CHUNK_BYTES = 768 * 1024  # rosbag2_storage_mcap's default chunk size


class TopicMetadata(TypedDict):
    """``topic_metadata`` of one topic in metadata.yaml."""

    name: str
    type: str
    serialization_format: str
    offered_qos_profiles: list[QosMapping]
    type_description_hash: str


class TopicEntry(TypedDict):
    """One item of ``topics_with_message_count``."""

    topic_metadata: TopicMetadata
    message_count: int


class Nanoseconds(TypedDict):
    nanoseconds: int


class NanosecondsSinceEpoch(TypedDict):
    nanoseconds_since_epoch: int


class FileEntry(TypedDict):
    """One item of ``files``."""

    path: str
    starting_time: NanosecondsSinceEpoch
    duration: Nanoseconds
    message_count: int


class BagfileInformation(TypedDict):
    """``rosbag2_bagfile_information``: metadata.yaml (version 9) of one bag."""

    version: int
    storage_identifier: str
    duration: Nanoseconds
    starting_time: NanosecondsSinceEpoch
    message_count: int
    topics_with_message_count: list[TopicEntry]
    compression_format: str
    compression_mode: str
    relative_file_paths: list[str]
    files: list[FileEntry]
    custom_data: dict[str, str] | None
    ros_distro: str


class Metadata(TypedDict):
    """The content of metadata.yaml."""

    rosbag2_bagfile_information: BagfileInformation


@dataclass
class TopicRecord:
    """A topic of a bag being written or read, with its message count so far."""

    name: str
    type: str
    offered_qos: tuple[Qos, ...] = ()
    type_hash: str = ""
    serialization_format: str = MESSAGE_ENCODING
    message_count: int = 0

    def metadata_entry(self) -> TopicEntry:
        return {
            "topic_metadata": {
                "name": self.name, "type": self.type,
                "serialization_format": self.serialization_format,
                "offered_qos_profiles": [q.to_dict() for q in self.offered_qos],
                "type_description_hash": self.type_hash,
            },
            "message_count": self.message_count,
        }


@dataclass
class Summary:
    """Times and counts of a bag's messages (log times, ns)."""

    start_ns: int | None = None
    end_ns: int | None = None
    message_count: int = 0
    topics: dict[str, TopicRecord] = field(default_factory=dict)

    def add(self, topic: str, log_time: int) -> None:
        self.topics[topic].message_count += 1
        self.message_count += 1
        if self.start_ns is None or log_time < self.start_ns:
            self.start_ns = log_time
        if self.end_ns is None or log_time > self.end_ns:
            self.end_ns = log_time


def storage_name(bag: Path) -> str:
    """File name of a bag's single MCAP storage file (rosbag2's ``<name>_0.mcap``)."""
    return f"{bag.name}_0.mcap"


def metadata_dict(summary: Summary, files: Sequence[str],
                  custom_data: dict[str, str] | None = None) -> Metadata:
    """The content of metadata.yaml (rosbag2 version 9, one storage file); ``custom_data``:
    rosbag2's free mapping of strings (None: none)."""
    start = summary.start_ns or 0
    duration = (summary.end_ns or 0) - start
    return {"rosbag2_bagfile_information": {
        "version": VERSION,
        "storage_identifier": STORAGE,
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": summary.message_count,
        "topics_with_message_count": [t.metadata_entry() for t in summary.topics.values()],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": list(files),
        "files": [{"path": name, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration},
                   "message_count": summary.message_count} for name in files],
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": ROS_DISTRO,
    }}


def write_metadata(bag: Path, summary: Summary, files: Sequence[str],
                   custom_data: dict[str, str] | None = None) -> Path:
    """Write metadata.yaml atomically (temporary file, then rename)."""
    path = bag / "metadata.yaml"
    tmp = bag / "metadata.yaml.tmp"
    tmp.write_text(yaml.safe_dump(metadata_dict(summary, files, custom_data),
                                  sort_keys=False), encoding="utf-8")
    os.replace(tmp, path)
    return path


class WriteThrough:
    """A file stream without user-space buffering: every record reaches the OS at once.

    ``mcap.Writer`` would wrap a raw file in a ``BufferedWriter``; this is not a RawIOBase,
    so what the writer has written survives a SIGKILL of the process.
    """

    def __init__(self, path: Path) -> None:
        self.file = open(path, "xb", buffering=0)  # noqa: SIM115 (closed in close())
        self.position = 0

    def write(self, data: bytes | memoryview) -> int:
        view = memoryview(data)
        while view:
            written = self.file.write(view)
            view = view[written:]
        self.position += len(data)
        return len(data)

    def tell(self) -> int:
        return self.position

    def flush(self) -> None:
        pass

    def fileno(self) -> int:
        return self.file.fileno()

    def close(self) -> None:
        self.file.close()


class McapStorage:
    """The MCAP side of a bag: schemas, channels and messages of rosbag2's ros2 profile."""

    def __init__(self, stream: WriteThrough, chunk_bytes: int) -> None:
        self.stream = stream
        # mcap's Writer is annotated to take an IO, but of a stream it was given (not a
        # RawIOBase) it calls only write, tell and flush, which WriteThrough has.
        self.mcap = Writer(cast(IO[bytes], stream), chunk_size=chunk_bytes,
                           compression=CompressionType.NONE)
        self.mcap.start(profile=PROFILE, library=LIBRARY)
        self.mcap.add_metadata("ROS_DISTRO", {"ROS_DISTRO": ROS_DISTRO})
        self.schemas: dict[str, int] = {}
        self.channels: dict[str, int] = {}

    def add_topic(self, topic: TopicRecord, definition: str) -> None:
        if topic.type not in self.schemas:
            self.schemas[topic.type] = self.mcap.register_schema(
                topic.type, SCHEMA_ENCODING, definition.encode("utf-8"))
        self.channels[topic.name] = self.mcap.register_channel(
            topic.name, topic.serialization_format, self.schemas[topic.type],
            {"offered_qos_profiles": dump_profiles(topic.offered_qos),
             "topic_type_hash": topic.type_hash})

    def write(self, topic: str, log_time: int, data: bytes, publish_time: int,
              sequence: int) -> None:
        self.mcap.add_message(self.channels[topic], log_time, data, publish_time, sequence)

    def close(self, serialized_metadata: str) -> None:
        self.mcap.add_metadata("rosbag2", {"serialized_metadata": serialized_metadata})
        self.mcap.finish()
        self.stream.flush()
        os.fsync(self.stream.fileno())
        self.stream.close()


class BagWriter:
    """Writes one bag directory; topics may be added at any time before :meth:`close`.

    Args:
        path: The bag directory; must not exist yet (rosbag2 never overwrites).
        chunk_bytes: Size at which a chunk is written to the file.
        definition_of: Message definition of a type (default: the installed .msg files).
    """

    def __init__(self, path: Path | str, *, chunk_bytes: int = DEFAULT_CHUNK_BYTES,
                 definition_of: Callable[[str], str] = definitions.full_definition) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"bag directory {str(self.path)!r} exists already; choose a new "
                           "one (bags are never overwritten)")
        self.definition_of = definition_of
        self.path.mkdir(parents=True)
        self.file_name = storage_name(self.path)
        self.summary = Summary()
        self.custom_data: dict[str, str] = {}  # metadata.yaml's custom_data, written at close
        self._seq = 0
        self.storage: McapStorage | None = McapStorage(
            WriteThrough(self.path / self.file_name), chunk_bytes)

    @property
    def topics(self) -> dict[str, TopicRecord]:
        return self.summary.topics

    def add_topic(self, name: str, msgtype: str, offered_qos: Sequence[Qos] = (),
                  type_hash: str | None = None) -> TopicRecord:
        """Declare a topic (its schema is written with the first chunk that uses it)."""
        if self.storage is None:
            raise BagError(f"bag {str(self.path)!r} is closed")
        if name in self.topics:
            raise BagError(f"topic {name!r} is already in bag {str(self.path)!r}")
        definition = self.definition_of(msgtype)
        if type_hash is None:
            type_hash = definitions.type_hash(msgtype)
        topic = TopicRecord(name, msgtype, tuple(offered_qos), type_hash)
        self.storage.add_topic(topic, definition)
        self.topics[name] = topic
        return topic

    def write(self, topic: str, log_time: int, data: bytes,
              publish_time: int | None = None) -> None:
        """Append one serialized (CDR) message of a declared topic."""
        if self.storage is None:
            raise BagError(f"bag {str(self.path)!r} is closed")
        if topic not in self.topics:
            raise BagError(f"topic {topic!r} was not added to bag {str(self.path)!r}")
        self._seq += 1
        self.storage.write(topic, log_time, data,
                           log_time if publish_time is None else publish_time, self._seq)
        self.summary.add(topic, log_time)

    def flush(self) -> None:
        """Write the chunk in progress to the file now (bounds what a SIGKILL can lose)."""
        if self.storage is not None:
            self.storage.mcap.flush()

    def close(self) -> Path:
        """Finish the MCAP file (summary, indexes) and write metadata.yaml; idempotent."""
        if self.storage is not None:
            storage, self.storage = self.storage, None
            meta = metadata_dict(self.summary, [self.file_name], self.custom_data)
            storage.close(yaml.safe_dump(meta["rosbag2_bagfile_information"],
                                         sort_keys=False))
            write_metadata(self.path, self.summary, [self.file_name], self.custom_data)
        return self.path / "metadata.yaml"
