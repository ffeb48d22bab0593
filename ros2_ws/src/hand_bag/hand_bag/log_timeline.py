"""Receive times to log times that never go back. Plain Python, no middleware.

A bag's readers order messages by log time (the MCAP index, `ros2 bag play`), so log time
going back would replay messages out of their recorded order. Receive times can go back:
the wall clock is stepped (NTP, an operator), or with use_sim_time the simulation is reset
and /clock starts again. What is done about it (chosen over writing it as it came, which
a time-ordered reader then interleaves with what came before):

- a small step back (under BACK_STEP_NS: clock slew, two threads' stamps crossing) is
  clamped: the message gets the last log time again;
- a larger one (a reset, a clock step) shifts the timeline: log times continue from the
  last one with the intervals as received, and the caller is told by how much, to warn.
  So a bag over a sim reset replays both runs, one after the other, in real time.
"""

from __future__ import annotations

from dataclasses import dataclass

# Bag time going back by more than this is a new timeline, not a clock's jitter.
BACK_STEP_NS = 100_000_000


@dataclass
class Stamp:
    log_ns: int
    shifted_ns: int = 0  # > 0: the receive clock went back this far; the timeline was shifted


class LogTimeline:
    """Monotonic log times from receive times: clamp small steps back, shift past large
    ones. `offset_ns` is what is added to receive times now (0 until a large step)."""

    def __init__(self, back_step_ns: int = BACK_STEP_NS) -> None:
        self.back_step_ns = int(back_step_ns)
        self.offset_ns = 0
        self.last_ns: int | None = None

    def stamp(self, receive_ns: int) -> Stamp:
        log_ns = receive_ns + self.offset_ns
        shifted = 0
        if self.last_ns is not None and log_ns < self.last_ns:
            back = self.last_ns - log_ns
            if back > self.back_step_ns:
                self.offset_ns += back
                shifted = back
            log_ns = self.last_ns
        self.last_ns = log_ns
        return Stamp(log_ns, shifted)
