"""Reading rosbag2 bags with MCAP storage: info, raw messages, deserialized messages.

The reading API for other tools (plots, analysis), no rclpy needed:

- :func:`bag_info` -> :class:`BagInfo` (duration, topics with types, QoS and counts);
- :func:`read_raw` yields :class:`RawMessage` (topic, type, log time, CDR bytes) in log-time
  order;
- :func:`read_messages` yields ``(topic, type, stamp_ns, msg)`` with ``msg`` deserialized by
  rosbags from the definitions stored in the bag itself (attribute access as in rclpy:
  ``msg.header.stamp.sec``; arrays of numbers are numpy arrays).

``stamp_ns`` is the bag's log time: the recorder's receive time (system clock) or, for a bag
recorded with ``--use-sim-time``, the ``/clock`` time at reception. Message header stamps are
inside ``msg``.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from rosbags.typesys import Stores, get_typestore

from colcos_bag import definitions, losses
from colcos_bag.errors import BagFormatError, NotABagError
from colcos_bag.metadata_qos import load_profiles
from colcos_interfaces_py.qos import Qos


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag."""

    name: str
    type: str
    message_count: int
    offered_qos: tuple[Qos, ...]
    type_hash: str
    serialization_format: str


@dataclass(frozen=True)
class BagInfo:
    """What metadata.yaml says about a bag."""

    path: Path
    version: int
    storage_identifier: str
    files: tuple[str, ...]
    start_ns: int
    duration_ns: int
    message_count: int
    topics: tuple[TopicInfo, ...]
    ros_distro: str
    # Per topic, messages published and not recorded (colcos_bag.losses; None: not
    # countable); empty for a bag without these counts (another recorder, a recovered bag).
    missed: dict[str, int | None] = field(default_factory=dict)

    @property
    def end_ns(self) -> int:
        return self.start_ns + self.duration_ns

    def topic(self, name: str) -> TopicInfo:
        for topic in self.topics:
            if topic.name == name:
                return topic
        raise KeyError(f"topic {name!r} is not in bag {str(self.path)!r}; it has "
                       f"{', '.join(t.name for t in self.topics)}")


@dataclass(frozen=True)
class RawMessage:
    """One stored message: CDR bytes as received."""

    topic: str
    type: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


def _load_metadata(bag: Path) -> dict[str, Any]:
    if not bag.is_dir():
        raise NotABagError(f"{str(bag)!r} is not a directory (a rosbag2 bag is a directory "
                           "with metadata.yaml and the storage file)")
    meta = bag / "metadata.yaml"
    if not meta.is_file():
        if any(bag.glob("*.mcap")):
            raise NotABagError(f"{str(bag)!r} has an MCAP file but no metadata.yaml: the "
                               f"recorder did not close it; run: colcos-bag recover {bag}")
        raise NotABagError(f"{str(bag)!r} is not a rosbag2 bag: no metadata.yaml")
    try:
        data = yaml.safe_load(meta.read_text(encoding="utf-8"))
        info = data["rosbag2_bagfile_information"]
    except (yaml.YAMLError, TypeError, KeyError) as err:
        raise BagFormatError(f"{str(meta)!r} is not rosbag2 metadata "
                             f"(no rosbag2_bagfile_information): {err!r}") from err
    if not isinstance(info, dict):
        raise BagFormatError(f"{str(meta)!r}: rosbag2_bagfile_information {info!r} is not a "
                             "mapping")
    return info


def bag_info(bag: Path | str) -> BagInfo:
    """Read a bag's metadata.yaml.

    Raises:
        NotABagError: the path is not a closed rosbag2 bag.
        BagFormatError: metadata.yaml is malformed or the storage is not MCAP.
    """
    bag = Path(bag)
    info = _load_metadata(bag)
    try:
        storage = str(info["storage_identifier"])
        if storage != "mcap":
            raise BagFormatError(f"bag {str(bag)!r} uses storage {storage!r}; colcos-bag "
                                 "reads only mcap")
        topics = tuple(
            TopicInfo(name=t["topic_metadata"]["name"], type=t["topic_metadata"]["type"],
                      message_count=int(t["message_count"]),
                      offered_qos=load_profiles(t["topic_metadata"].get("offered_qos_profiles")),
                      type_hash=str(t["topic_metadata"].get("type_description_hash") or ""),
                      serialization_format=t["topic_metadata"]["serialization_format"])
            for t in info.get("topics_with_message_count") or [])
        return BagInfo(path=bag, version=int(info["version"]), storage_identifier=storage,
                       files=tuple(info["relative_file_paths"]),
                       start_ns=int(info["starting_time"]["nanoseconds_since_epoch"]),
                       duration_ns=int(info["duration"]["nanoseconds"]),
                       message_count=int(info["message_count"]), topics=topics,
                       ros_distro=str(info.get("ros_distro") or ""),
                       missed=losses.from_custom_data(info.get("custom_data")))
    except (KeyError, TypeError, ValueError) as err:
        raise BagFormatError(f"metadata.yaml of {str(bag)!r} lacks or mistypes {err!r}") from err


def read_raw(bag: Path | str, topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
    """Serialized messages of a bag in log-time order, optionally of some topics only."""
    info = bag_info(bag)
    wanted = None if topics is None else set(topics)
    for name in info.files:
        path = info.path / name
        if not path.is_file():
            raise NotABagError(f"storage file {str(path)!r} listed in metadata.yaml is missing")
        with path.open("rb") as stream:
            try:
                reader = make_reader(stream)
                for schema, channel, message in reader.iter_messages(
                        topics=None if wanted is None else sorted(wanted),
                        log_time_order=True):
                    yield RawMessage(channel.topic, schema.name if schema else "",
                                     message.log_time, message.publish_time,
                                     bytes(message.data))
            except McapError as err:
                raise BagFormatError(f"{str(path)!r} is not a readable MCAP file: {err}; "
                                     f"try: colcos-bag recover {info.path}") from err


def schemas(bag: Path | str) -> dict[str, str]:
    """Message definitions stored in a bag's MCAP file(s), by type name."""
    info = bag_info(bag)
    found: dict[str, str] = {}
    for name in info.files:
        with (info.path / name).open("rb") as stream:
            summary = make_reader(stream).get_summary()
            if summary is None:
                raise BagFormatError(f"{str(info.path / name)!r} has no summary section; try: "
                                     f"colcos-bag recover {info.path}")
            for schema in summary.schemas.values():
                found[schema.name] = schema.data.decode("utf-8")
    return found


def read_messages(bag: Path | str, topics: Iterable[str] | None = None
                  ) -> Iterator[tuple[str, str, int, Any]]:
    """``(topic, type, stamp_ns, msg)`` of every message, deserialized, in log-time order."""
    store = get_typestore(Stores.EMPTY)
    for typename, text in schemas(bag).items():
        definitions.register(store, typename, text)
    for raw in read_raw(bag, topics):
        yield raw.topic, raw.type, raw.log_time_ns, store.deserialize_cdr(raw.data, raw.type)
