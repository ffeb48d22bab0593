"""Time, Duration and a ROS clock that follows /clock when use_sim_time is set."""

from __future__ import annotations

import enum
import time as _time
from typing import Any

from hand_runtime.messages import msg_type

_NS = 1_000_000_000


class Duration:
    def __init__(self, *, seconds: float = 0.0, nanoseconds: int = 0) -> None:
        self.nanoseconds = int(round(seconds * _NS)) + int(nanoseconds)

    def __repr__(self) -> str:
        return f"Duration(nanoseconds={self.nanoseconds})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Duration) and other.nanoseconds == self.nanoseconds

    def __lt__(self, other: "Duration") -> bool:
        return self.nanoseconds < other.nanoseconds


class Time:
    """A point in time in nanoseconds (rclpy.time.Time)."""

    def __init__(self, *, seconds: float = 0.0, nanoseconds: int = 0) -> None:
        self.nanoseconds = int(round(seconds * _NS)) + int(nanoseconds)

    @classmethod
    def from_msg(cls, msg: Any) -> "Time":
        return cls(nanoseconds=msg.sec * _NS + msg.nanosec)

    def to_msg(self) -> Any:
        sec, nanosec = divmod(self.nanoseconds, _NS)
        return msg_type("builtin_interfaces/msg/Time")(sec=sec, nanosec=nanosec)

    def seconds_nanoseconds(self) -> tuple[int, int]:
        return divmod(self.nanoseconds, _NS)

    def __sub__(self, other: "Time | Duration") -> "Time | Duration":
        if isinstance(other, Duration):
            return Time(nanoseconds=self.nanoseconds - other.nanoseconds)
        return Duration(nanoseconds=self.nanoseconds - other.nanoseconds)

    def __add__(self, other: Duration) -> "Time":
        return Time(nanoseconds=self.nanoseconds + other.nanoseconds)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Time) and other.nanoseconds == self.nanoseconds

    def __lt__(self, other: "Time") -> bool:
        return self.nanoseconds < other.nanoseconds

    def __le__(self, other: "Time") -> bool:
        return self.nanoseconds <= other.nanoseconds

    def __repr__(self) -> str:
        return f"Time(nanoseconds={self.nanoseconds})"


class ClockType(enum.IntEnum):
    """rclpy.clock.ClockType."""

    UNINITIALIZED = 0
    ROS_TIME = 1
    SYSTEM_TIME = 2
    STEADY_TIME = 3


class Clock:
    """ROS time: the system clock, or the last /clock message once sim time is on.
    A STEADY_TIME clock is the monotonic clock and never follows /clock."""

    def __init__(self, *, clock_type: ClockType = ClockType.ROS_TIME) -> None:
        self.clock_type = ClockType(clock_type)
        self._sim_ns: int | None = None
        self._use_sim_time = False

    @property
    def use_sim_time(self) -> bool:
        return self._use_sim_time

    @use_sim_time.setter
    def use_sim_time(self, enabled: bool) -> None:
        self._use_sim_time = bool(enabled) and self.clock_type == ClockType.ROS_TIME

    def now(self) -> Time:
        if self._use_sim_time:
            return Time(nanoseconds=self._sim_ns or 0)
        if self.clock_type == ClockType.STEADY_TIME:
            return Time(nanoseconds=_time.monotonic_ns())
        return Time(nanoseconds=_time.time_ns())

    def set_sim_time(self, nanoseconds: int) -> None:
        self._sim_ns = nanoseconds

    @property
    def has_sim_time(self) -> bool:
        return self._sim_ns is not None
