"""Checking named commands (JointState-style name + position lists) against limits.

Shared by every node that turns a topic into actuator motion, so that the same bad
input gets the same safe reaction everywhere: the message is refused whole, or its
values are clamped into the limits, never passed on past a limit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np


@dataclass(frozen=True)
class CheckedCommand:
    """Indices into the validator's name list and the (clamped) values for them."""

    indices: np.ndarray
    values: np.ndarray
    clamped: tuple[str, ...]  # names whose value was outside its limits


class CommandRejected(ValueError):
    """The whole message is refused; the text says why (for a rate-limited warning)."""


class CommandValidator:
    def __init__(self, names: Sequence[str], lower: Sequence[float],
                 upper: Sequence[float]) -> None:
        self.names = list(names)
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        if not (len(self.names) == len(self.lower) == len(self.upper)):
            raise ValueError("names, lower and upper limits must have the same length")
        self._index = {n: i for i, n in enumerate(self.names)}

    def check(self, names: Sequence[str], values: Sequence[float]) -> CheckedCommand:
        """Names may be empty, then values must cover every name in order."""
        values = np.asarray(values, dtype=float).reshape(-1)
        if len(names) == 0:
            if len(values) != len(self.names):
                raise CommandRejected(f"no names given and {len(values)} values for "
                                      f"{len(self.names)} actuators")
            indices = np.arange(len(self.names))
        else:
            if len(names) != len(values):
                raise CommandRejected(f"{len(names)} names but {len(values)} values")
            unknown = [n for n in names if n not in self._index]
            if unknown:
                raise CommandRejected(f"unknown name(s): {', '.join(unknown[:5])}")
            if len(set(names)) != len(names):
                raise CommandRejected("a name appears twice")
            indices = np.array([self._index[n] for n in names], dtype=int)
        if not np.all(np.isfinite(values)):
            raise CommandRejected("NaN or infinite value")
        lo, hi = self.lower[indices], self.upper[indices]
        clamped_values = np.clip(values, lo, hi)
        clamped = tuple(self.names[i] for i, v, c in zip(indices, values, clamped_values)
                        if v != c)
        return CheckedCommand(indices, clamped_values, clamped)


class StampOrder:
    """Refuses messages stamped earlier than the last one accepted (a late, reordered or
    replayed command). Unstamped messages (stamp 0, as `topic pub` sends) always pass."""

    SAME_CLOCK_NS = 1_000_000_000  # stamps this near a clock's time were stamped on it

    def __init__(self) -> None:
        self.last_ns = 0
        self._jumped_from_ns: int | None = None

    def check(self, stamp_ns: int, now_ns: int | None = None) -> None:
        """Raise CommandRejected for a stamp out of order; `now_ns`: the time of the clock
        that went back at the last reset, if it did (see reset)."""
        if stamp_ns == 0:
            return
        if self._jumped_from_ns is not None and now_ns is not None:
            if now_ns > self._jumped_from_ns:
                self._jumped_from_ns = None  # past the old timeline: nothing stale is left
            elif now_ns + self.SAME_CLOCK_NS < stamp_ns <= (self._jumped_from_ns
                                                          + self.SAME_CLOCK_NS):
                raise CommandRejected(
                    f"stamp {stamp_ns * 1e-9:.3f} s is from before the clock went back to "
                    f"{now_ns * 1e-9:.3f} s (a reset): sent before it, still in flight")
        if stamp_ns < self.last_ns:
            raise CommandRejected(f"stamp {stamp_ns * 1e-9:.3f} s is older than the last "
                                  f"command's {self.last_ns * 1e-9:.3f} s (out of order)")
        self.last_ns = stamp_ns

    def reset(self, clock_went_back_from_ns: int | None = None) -> None:
        """Forget the order. `clock_went_back_from_ns`: the clock commands are stamped on
        (a simulator's) jumped back from that time. Commands stamped on it before the jump
        may still be in flight; accepted, they would put the order ahead of the new
        timeline and refuse every new command, so until the clock passes that time again
        they are refused (check's `now_ns`). Stamps on another clock (wall time) are not.
        A second reset before the clock passed the first one's time keeps the later of
        the two (stale commands from before the first may still come)."""
        was, armed = self.last_ns, self._jumped_from_ns
        self.last_ns = 0
        if clock_went_back_from_ns is None:
            self._jumped_from_ns = None
        elif armed is not None:
            self._jumped_from_ns = max(armed, clock_went_back_from_ns)
        elif abs(was - clock_went_back_from_ns) < self.SAME_CLOCK_NS:
            self._jumped_from_ns = clock_went_back_from_ns


def check_command_message(msg: Any, validator: CommandValidator, stamp_order: StampOrder,
                          logger: Any, topic: str = "actuator_commands",
                          now_ns: int | None = None) -> CheckedCommand | None:
    """A JointState-style command checked against stamp order and limits, or None if refused.
    `now_ns`: the receiver's clock, for StampOrder after a reset that sent it back.

    Refusals and clamps are logged, rate-limited (one line a second), by `logger`."""
    try:
        stamp_order.check(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec,
                          now_ns)
        cmd = validator.check(list(msg.name), msg.position)
    except CommandRejected as exc:
        logger.warning(f"ignoring {topic}: {exc}", throttle_duration_sec=1.0)
        return None
    if cmd.clamped:
        logger.warning(f"clamped servo targets to their range: {', '.join(cmd.clamped)}",
                       throttle_duration_sec=1.0)
    return cmd
