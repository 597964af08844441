"""Text reports of bags (``colcos-bag info`` shows what ``ros2 bag info`` shows)."""

from __future__ import annotations

from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from colcos_bag.reader import BagInfo
    from colcos_bag.recover import Recovery


def _time(ns: int) -> str:
    stamp = datetime.fromtimestamp(ns / 1e9, tz=timezone.utc)
    return f"{stamp:%b %d %Y %H:%M:%S}.{ns % 1_000_000_000:09d} UTC ({ns / 1e9:.9f})"


def _size(path: Path) -> str:
    total = sum(f.stat().st_size for f in path.iterdir() if f.is_file())
    return f"{total / 2**20:.1f} MiB" if total >= 2**20 else f"{total / 2**10:.1f} KiB"


def format_info(info: BagInfo) -> str:
    """The summary of a :class:`~colcos_bag.reader.BagInfo`."""
    lines = [
        f"Files:             {', '.join(info.files)}",
        f"Bag size:          {_size(info.path)}",
        f"Storage id:        {info.storage_identifier}",
        f"ROS Distro:        {info.ros_distro}",
        f"Duration:          {info.duration_ns / 1e9:.9f}s",
        f"Start:             {_time(info.start_ns)}",
        f"End:               {_time(info.end_ns)}",
        f"Messages:          {info.message_count}",
    ]
    if info.missed:
        counted = [c for c in info.missed.values() if c is not None]
        unknown = len(info.missed) - len(counted)
        lines.append(f"Missed messages:   {sum(counted)} (publisher sequence gaps"
                     + (f"; {unknown} topics not countable)" if unknown else ")"))
    lines.append(f"Topic information: {len(info.topics)} topics")
    width = max((len(t.name) for t in info.topics), default=0)
    type_width = max((len(t.type) for t in info.topics), default=0)
    for topic in info.topics:
        qos = topic.offered_qos[0] if topic.offered_qos else None
        offered = (f"{qos.reliability}/{qos.durability}" if qos else "no publisher seen")
        missed = ""
        if topic.name in info.missed:
            count = info.missed[topic.name]
            missed = f" | Missed: {'unknown' if count is None else count}"
        lines.append(f"  Topic: {topic.name:<{width}} | Type: {topic.type:<{type_width}} | "
                     f"Count: {topic.message_count:>7}{missed} | Serialization Format: "
                     f"{topic.serialization_format} | QoS: {offered}")
    return "\n".join(lines)


def format_recovery(result: Recovery) -> str:
    """What :func:`~colcos_bag.recover.recover` rebuilt."""
    return (f"recovered {result.messages} messages in {result.chunks} complete chunks on "
            f"{result.topics} topics; dropped {result.dropped_bytes} bytes of an unfinished "
            f"record at the end; the original file is kept as {result.backup.name}")
