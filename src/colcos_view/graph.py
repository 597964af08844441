"""Which topics of the ROS graph a viewer shows, and how that changes (plain, no ROS).

Like foxglove_bridge: a topic is shown while it has a publisher other than the viewer
itself and exactly one type; hidden topics (a name part starting with ``_``, such as the
lockstep barrier's) only when asked.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass


def hidden(topic: str) -> bool:
    """A hidden name (ROS convention): some part of it starts with ``_``."""
    return any(part.startswith("_") for part in topic.split("/"))


@dataclass(frozen=True)
class Changes:
    """What appeared (topic: type), what went, and topics left out for having several types
    (topic: types)."""

    appeared: dict[str, str]
    gone: tuple[str, ...]
    ambiguous: dict[str, tuple[str, ...]]


def changes(shown: Mapping[str, str], graph: Iterable[tuple[str, Sequence[str]]],
            publishers: Callable[[str], int], *, show_hidden: bool = False) -> Changes:
    """The changes from ``shown`` to the ``graph`` (``get_topic_names_and_types``);
    ``publishers(topic)`` counts a topic's publishers other than the viewer's own. A shown
    topic whose type changed goes and comes back with the new type."""
    now: dict[str, str] = {}
    ambiguous: dict[str, tuple[str, ...]] = {}
    for topic, types in graph:
        if (hidden(topic) and not show_hidden) or publishers(topic) < 1:
            continue
        if len(types) != 1:
            ambiguous[topic] = tuple(types)
            continue
        now[topic] = types[0]
    gone = tuple(sorted(t for t in shown if now.get(t) != shown[t]))
    appeared = {t: now[t] for t in sorted(now) if shown.get(t) != now[t]}
    return Changes(appeared, gone, ambiguous)
