"""The servo-bus interface: send batches of Futaba packets to RS-485 segments, get results.

A transport (`can_bus.CanServoBus`, `serial_bus.SerialServoBus`) moves bytes; what the bytes
mean is decided here, once, for every transport: `interpret` finds the reply a request
asked for in whatever the line returned (noise, the host's own echo, partial bytes).
"""

from __future__ import annotations

import abc
import functools
from dataclasses import dataclass
from enum import Enum

from hand_servo_bridge import protocol as p
from hand_servo_bridge.servo_map import ServoMap


class BusUnavailable(RuntimeError):
    """The adapter is gone (unplugged, bus-off, port closed): reopen() and try again."""


class Outcome(str, Enum):
    OK = "ok"                  # the reply asked for arrived, checksum and section right
    NO_REPLY_WANTED = "sent"   # long, broadcast or no-reply packets
    TIMEOUT = "timeout"        # nothing (or not enough) came back in time
    CORRUPT = "corrupt"        # bytes came back but no valid matching reply among them
    REJECTED = "rejected"      # the gateway refused the packet (it did not parse)
    LINK_LOST = "link lost"    # the gateway did not answer the whole batch


@dataclass(frozen=True)
class Result:
    command: p.Command
    outcome: Outcome
    reply: p.Reply | p.Acknowledge | None = None

    @property
    def ok(self) -> bool:
        return self.outcome in (Outcome.OK, Outcome.NO_REPLY_WANTED)


# The bridge sends the same status reads every cycle: decode each packet once (Command
# is immutable; goal packets change and simply fall out of the cache).
_decode = functools.lru_cache(maxsize=1024)(p.decode_command)


def interpret(packet: bytes, raw: bytes) -> Result:
    """The result of one request from the raw bytes the line gave back."""
    command = _decode(bytes(packet))
    if not command.wants_reply():
        return Result(command, Outcome.NO_REPLY_WANTED)
    if raw[:2] == p.REPLY_HEADER:  # the usual case, the reply alone: no stream parsing
        try:
            reply = p.decode_reply(raw)
        except p.ProtocolError:
            reply = None
        if p.matches(command, reply):
            return Result(command, Outcome.OK, reply)
    parser = p.StreamParser(expect_ack=command.reply_request == p.ReplyRequest.ACK)
    found = parser.feed(raw) + parser.give_up_partial()
    for item in found:
        if p.matches(command, item):
            return Result(command, Outcome.OK, item)  # type: ignore[arg-type]
    answers = [x for x in found if not isinstance(x, p.Command)]  # drop the echo
    if not answers and parser.bad_packets == 0:
        return Result(command, Outcome.TIMEOUT)  # nothing but echo and noise came back
    return Result(command, Outcome.CORRUPT)


def full_update_line_time_s(servo_map: ServoMap) -> float:
    """RS-485 time of one full-hand update, the busiest segment's: its goal long packet
    (VID + 2 goal bytes per servo), then per servo the 8-byte status request (42-59),
    the return delay and the 26-byte reply, at 10 bits a byte. Segments run in parallel,
    so 1 / this is the fastest full-hand rate the lines allow."""
    status = p.FIXED_BYTES + p.REPLY_SECTIONS[p.ReplyRequest.MEMORY_42_59][1]
    worst = 0.0
    for segment in servo_map.segments:
        n = len(servo_map.on_segment(segment))
        wire = p.FIXED_BYTES + 3 * n + n * (p.FIXED_BYTES + status)
        worst = max(worst, p.wire_time_s(wire, servo_map.baud)
                    + n * p.return_delay_s(servo_map.return_delay_index))
    return worst


def reply_time_s(command: p.Command, baud: int, return_delay_index: int) -> float:
    """Line time from the end of the request to the end of its reply."""
    if not command.wants_reply():
        return 0.0
    section = command.expected_reply()
    size = 1 if section is None else p.FIXED_BYTES + section[1]
    return p.return_delay_s(return_delay_index) + p.wire_time_s(size, baud)


class ServoBus(abc.ABC):
    """One or more RS-485 segments. Segments run in parallel; on one segment packets go
    one at a time, each waiting for its reply (the protocol allows one outstanding)."""

    n_segments: int
    # Batches that may wait behind the one on the line (submit() before collect()): a
    # transport that only runs a batch when it is collected gains nothing from any.
    max_pipeline: int = 0

    @abc.abstractmethod
    def transact(self, batches: dict[int, list[bytes]], timeout: float) -> dict[int, list[Result]]:
        """Run each segment's packets in order; all segments at once. A segment whose
        link did not answer within `timeout` gets LINK_LOST for every packet. Raises
        BusUnavailable when the adapter itself fails."""

    def submit(self, batches: dict[int, list[bytes]], urgent: bool = False) -> object:
        """Start a transaction without waiting (a bus that can queue batches behind the one
        on the line overrides this, and `urgent` then jumps that queue); collect() waits
        for its results."""
        return batches

    def collect(self, token: object, timeout: float) -> dict[int, list[Result]]:
        return self.transact(token, timeout)  # type: ignore[arg-type]

    def last_heard(self, segment: int) -> float:
        """Monotonic time anything last came back from a segment, late answers included
        (-inf: never, or a transport that cannot tell)."""
        return float("-inf")

    @abc.abstractmethod
    def reopen(self) -> None:
        """Close whatever is open and open the adapter again (raises BusUnavailable)."""

    @abc.abstractmethod
    def close(self) -> None: ...

    @property
    def description(self) -> str:
        return type(self).__name__


def lost(packets: list[bytes]) -> list[Result]:
    """Every packet of a batch the link lost: not even writes are known to have arrived."""
    return [Result(_decode(bytes(packet)), Outcome.LINK_LOST) for packet in packets]
