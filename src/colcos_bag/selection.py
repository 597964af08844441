"""Which topics a recorder takes: named ones, or all, minus an exclusion regex."""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from colcos_bag.errors import BagError


@dataclass(frozen=True)
class TopicSelection:
    """Named topics (exact names), or every topic with ``all_topics``; ``exclude`` wins."""

    topics: tuple[str, ...] = ()
    all_topics: bool = False
    exclude: str | None = None

    def __post_init__(self) -> None:
        if not self.topics and not self.all_topics:
            raise BagError("no topics to record: name some topics or give --all")
        for topic in self.topics:
            if not topic.startswith("/"):
                raise BagError(f"topic {topic!r} must be an absolute name (start with '/')")
        if self.exclude is not None:
            try:
                re.compile(self.exclude)
            except re.error as err:
                raise BagError(f"--exclude {self.exclude!r} is not a regular expression: "
                               f"{err}") from err

    @classmethod
    def of(cls, topics: Sequence[str], all_topics: bool, exclude: str | None) -> TopicSelection:
        return cls(tuple(topics), all_topics, exclude)

    def wants(self, topic: str) -> bool:
        """True for a topic to record; hidden topics (a ``/_`` part) only when named."""
        if self.exclude is not None and re.search(self.exclude, topic):
            return False
        if topic in self.topics:
            return True
        return self.all_topics and "/_" not in topic
