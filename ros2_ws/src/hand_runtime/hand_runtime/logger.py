"""rclpy-style loggers: severity levels, throttle_duration_sec, once, skip_first."""

from __future__ import annotations

import sys
import time
from typing import Any, Callable

LEVELS = {"debug": 10, "info": 20, "warn": 30, "error": 40, "fatal": 50}
_default_level = "info"
_named_levels: dict[str, str] = {}  # from --log-level name:=level


def set_default_level(level: str) -> None:
    global _default_level
    _default_level = level


def set_named_levels(levels: dict[str, str]) -> None:
    """Levels for loggers by their full name (`hand.hand_sim`), as --log-level
    name:=level gives them."""
    _named_levels.clear()
    _named_levels.update(levels)


class Logger:
    def __init__(self, name: str, level: str | None = None,
                 sink: Callable[[str, str, str, str, int], None] | None = None) -> None:
        self.name = name
        self._level = level
        self.sink = sink  # also send each record here: (level, name, message, file, line)
        self._last: dict[tuple[str, int], float] = {}
        self._seen: set[tuple[str, int]] = set()

    def get_child(self, suffix: str) -> "Logger":
        return Logger(f"{self.name}.{suffix}", self._level, self.sink)

    def set_level(self, level: str) -> None:
        self._level = level

    def get_effective_level(self) -> str:
        return self._level or _named_levels.get(self.name) or _default_level

    def is_enabled_for(self, level: str) -> bool:
        return LEVELS[level] >= LEVELS[self.get_effective_level()]

    def log(self, message: str, level: str, *, throttle_duration_sec: float | None = None,
            once: bool = False, skip_first: bool = False, **_: Any) -> bool:
        if not self.is_enabled_for(level):
            return False
        # rclpy keys throttling per call site; so do we (the caller's code line).
        frame = sys._getframe(2)
        key = (frame.f_code.co_filename, frame.f_lineno)
        if once or skip_first:
            first = key not in self._seen
            self._seen.add(key)
            if (once and not first) or (skip_first and first):
                return False
        if throttle_duration_sec:
            now = time.monotonic()
            if now - self._last.get(key, -1e18) < throttle_duration_sec:
                return False
            self._last[key] = now
        stamp = time.time()
        print(f"[{level.upper()}] [{stamp:.9f}] [{self.name}]: {message}", file=sys.stderr,
              flush=True)
        if self.sink is not None:
            self.sink(level, self.name, message, frame.f_code.co_filename, frame.f_lineno)
        return True

    def debug(self, message: str, **kw: Any) -> bool:
        return self.log(message, "debug", **kw)

    def info(self, message: str, **kw: Any) -> bool:
        return self.log(message, "info", **kw)

    def warning(self, message: str, **kw: Any) -> bool:
        return self.log(message, "warn", **kw)

    warn = warning

    def error(self, message: str, **kw: Any) -> bool:
        return self.log(message, "error", **kw)

    def fatal(self, message: str, **kw: Any) -> bool:
        return self.log(message, "fatal", **kw)
