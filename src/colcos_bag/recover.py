"""Rebuilding a bag whose recorder died (SIGKILL, power loss): no metadata.yaml, no summary.

The MCAP file is read record by record from the start; every complete chunk (and the
schemas, channels and messages in it) is kept, the unfinished record at the end is dropped.
The kept records are written to a new, properly finished MCAP file, the original is kept as
``<name>.mcap.unrecovered``, and metadata.yaml is written from the channels' metadata.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from pathlib import Path

import yaml

from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from colcos_bag.errors import BagError, NotABagError
from colcos_bag.metadata_qos import load_profiles
from colcos_bag.writer import (McapStorage, Summary, TopicRecord, WriteThrough, metadata_dict,
                               write_metadata)


@dataclass(frozen=True)
class Recovery:
    """What :func:`recover` kept."""

    messages: int
    chunks: int
    topics: int
    dropped_bytes: int
    backup: Path


def _storage_file(bag: Path) -> Path:
    if not bag.is_dir():
        raise NotABagError(f"{str(bag)!r} is not a directory (give the bag directory)")
    files = sorted(p for p in bag.glob("*.mcap"))
    if not files:
        raise NotABagError(f"{str(bag)!r} has no .mcap file to recover")
    if len(files) > 1:
        raise BagError(f"{str(bag)!r} has several .mcap files ({', '.join(f.name for f in files)});"
                       " colcos-bag writes one per bag")
    return files[0]


def _scan(path: Path) -> tuple[list[Schema], list[Channel], list[Message], int, int]:
    """Schemas, channels, messages of the complete records; chunks; bytes read."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    chunks = 0
    with path.open("rb") as stream:
        reader = StreamReader(stream, skip_magic=False, emit_chunks=True)
        good = 8
        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    inner = _chunk_records(record)
                    chunks += 1
                    for item in inner:
                        _keep(item, schemas, channels, messages)
                else:
                    _keep(record, schemas, channels, messages)
                good = stream.tell()
        except (McapError, EOFError, ValueError, OSError, struct.error):
            pass  # the unfinished record at the end
    return list(schemas.values()), list(channels.values()), messages, chunks, good


def _chunk_records(chunk: Chunk) -> list[object]:
    if chunk.compression not in ("", None):
        raise BagError(f"chunk compression {chunk.compression!r}: colcos-bag writes "
                       "uncompressed chunks and recovers only those")
    return list(breakup_chunk(chunk))


def _keep(record: object, schemas: dict[int, Schema], channels: dict[int, Channel],
          messages: list[Message]) -> None:
    if isinstance(record, Schema):
        schemas[record.id] = record
    elif isinstance(record, Channel):
        channels[record.id] = record
    elif isinstance(record, Message):
        messages.append(record)


def recover(bag: Path | str) -> Recovery:
    """Rebuild ``bag`` from the complete chunks of its MCAP file.

    Raises:
        NotABagError: no MCAP file in the directory.
        BagError: the bag was closed properly (nothing to recover) or is not ours to fix.
    """
    bag = Path(bag)
    path = _storage_file(bag)
    if (bag / "metadata.yaml").is_file():
        raise BagError(f"{str(bag)!r} has a metadata.yaml: it was closed properly, nothing "
                       "to recover")
    schemas, channels, messages, chunks, good = _scan(path)
    schema_of = {s.id: s for s in schemas}
    size = path.stat().st_size
    backup = path.with_name(path.name + ".unrecovered")
    os.replace(path, backup)
    storage = McapStorage(WriteThrough(path), chunk_bytes=768 * 1024)
    summary = Summary()
    for channel in channels:
        schema = schema_of.get(channel.schema_id)
        if schema is None:
            continue
        topic = TopicRecord(channel.topic, schema.name,
                            load_profiles(channel.metadata.get("offered_qos_profiles", "")),
                            channel.metadata.get("topic_type_hash", ""),
                            channel.message_encoding)
        storage.add_topic(topic, schema.data.decode("utf-8"))
        summary.topics[topic.name] = topic
    topic_of = {c.id: c.topic for c in channels if c.topic in summary.topics}
    kept = 0
    for message in sorted(messages, key=lambda m: m.log_time):
        name = topic_of.get(message.channel_id)
        if name is None:
            continue
        storage.write(name, message.log_time, message.data, message.publish_time,
                      message.sequence)
        summary.add(name, message.log_time)
        kept += 1
    meta = metadata_dict(summary, [path.name])
    storage.close(yaml.safe_dump(meta["rosbag2_bagfile_information"], sort_keys=False))
    write_metadata(bag, summary, [path.name])
    return Recovery(messages=kept, chunks=chunks, topics=len(summary.topics),
                    dropped_bytes=size - good, backup=backup)
