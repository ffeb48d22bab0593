"""Which topics to record or play: all, a list, a regex, minus an exclude regex."""

from __future__ import annotations

import re
from collections.abc import Iterable


class TopicSelection:
    """`ros2 bag`'s rules: listed names and names matching `regex` (search, as rosbag2),
    or every topic when neither is given; `exclude` removes matches."""

    def __init__(self, topics: Iterable[str] = (), regex: str = "", exclude: str = "") -> None:
        self.topics = {t.strip() for t in topics if t.strip()}
        try:
            self.regex = re.compile(regex) if regex else None
            self.exclude = re.compile(exclude) if exclude else None
        except re.error as exc:
            raise ValueError(f"bad topic regex: {exc}") from None

    @classmethod
    def from_text(cls, topics: str, regex: str = "", exclude: str = "") -> "TopicSelection":
        """Topics given as one string separated by commas or spaces (a node parameter)."""
        return cls(re.split(r"[,\s]+", topics), regex, exclude)

    @property
    def everything(self) -> bool:
        return not self.topics and self.regex is None

    def wants(self, topic: str) -> bool:
        if self.exclude is not None and self.exclude.search(topic):
            return False
        if self.everything:
            return True
        return topic in self.topics or bool(self.regex and self.regex.search(topic))
