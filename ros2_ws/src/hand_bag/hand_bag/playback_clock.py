"""Bag time to wall time for playback: rate, pause and resume. No middleware."""

from __future__ import annotations

import time
from typing import Callable


class PlaybackClock:
    """Maps bag timestamps to monotonic wall deadlines.

    `rate` scales time (2.0 plays twice as fast); rate 0 means as fast as possible: every
    deadline is now. Pausing freezes bag time; resuming continues from where it stopped.
    """

    def __init__(self, rate: float = 1.0, now_ns: Callable[[], int] = time.monotonic_ns) -> None:
        if not rate >= 0:
            raise ValueError(f"rate must be >= 0 (0: as fast as possible), got {rate}")
        self.rate = float(rate)
        self._now = now_ns
        self._wall0 = 0
        self._bag0 = 0
        self._paused_at: int | None = None
        self.last_bag_ns = 0  # the latest bag time handed out (rate 0's notion of "now")

    def start(self, bag_ns: int, paused: bool = False) -> None:
        """Bag time `bag_ns` is now."""
        self._wall0, self._bag0 = self._now(), bag_ns
        self.last_bag_ns = bag_ns
        self._paused_at = bag_ns if paused else None

    @property
    def paused(self) -> bool:
        return self._paused_at is not None

    def pause(self) -> None:
        if self._paused_at is None:
            self._paused_at = self.bag_now()

    def resume(self) -> None:
        if self._paused_at is not None:
            self.start(self._paused_at)

    def toggle(self) -> None:
        self.resume() if self.paused else self.pause()

    def bag_now(self) -> int:
        """The bag time that corresponds to now."""
        if self._paused_at is not None:
            return self._paused_at
        if self.rate == 0:
            return self.last_bag_ns
        return self._bag0 + int((self._now() - self._wall0) * self.rate)

    def wait_ns(self, bag_ns: int) -> int:
        """Nanoseconds of wall time until bag time `bag_ns` is due (<= 0: due now)."""
        if self._paused_at is not None:
            return 1 << 62
        if self.rate == 0:
            return 0
        return self._wall0 + int((bag_ns - self._bag0) / self.rate) - self._now()
