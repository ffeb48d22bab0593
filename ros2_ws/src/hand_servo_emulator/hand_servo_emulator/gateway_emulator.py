"""The forearm gateway, emulated: CAN (ISO-TP) on one side, the emulator's RS-485 segments
on the other, behaving as hand_servo_bridge's README's gateway spec says.

One thread does it all, as the gateway's firmware loop would: it reads CAN frames, and
each segment's line keeps its own clock (wire time at the baud rate, return delay, reply
time), so segments overlap exactly as separate RS-485 transceivers would. A request that
arrives while its line is busy waits in that segment's queue and starts the moment the
line frees; the answer leaves when the line would have carried its last reply. One
thread and no sleeping workers: Python's time to run a batch (or to wake up) delays an
answer a little but never slows a line down, and the threads do not fight for the GIL.
"""

from __future__ import annotations

import collections
import threading
import time
from typing import Callable

import can

from hand_servo_bridge import gateway_frames as gf
from hand_servo_bridge import protocol as p
from hand_servo_bridge.bus import BusUnavailable
from hand_servo_bridge.can_link import (
    REQUEST_ID_BASE, RESPONSE_ID_BASE, IsoTpLink, add_segments,
)
from hand_servo_emulator.emulator import HandEmulator, Segment

IDLE_POLL_S = 0.005  # longest wait for CAN frames when no line has anything due
QUEUE_WAITING = 4    # requests a segment holds behind the one on its line (the gateway spec)


class SegmentLine:
    """One RS-485 line's queue and clock. `add()` queues a request (an urgent one drops
    what waits and goes next); `run(now)` starts each batch the moment the line is free
    and hands out the answers that are due; `due()` says when to call it again."""

    def __init__(self, segment: Segment) -> None:
        self.segment = segment
        self.queue: collections.deque[tuple[float, bytes, bool]] = collections.deque()
        self.free_at = float("-inf")  # monotonic time the line finishes what it was given
        # (due at, response payload, urgent), in line order
        self.answers: collections.deque[tuple[float, bytes, bool]] = collections.deque()
        self.batches = 0
        self.dropped = 0  # requests never run: queue full, or dropped by an urgent one
        self.urgent_wait = 0.0  # line time the last urgent request waited for the line

    def add(self, now: float, payload: bytes, urgent: bool = False) -> None:
        if urgent:
            self.dropped += len(self.queue)
            self.queue.clear()
        elif len(self.queue) >= QUEUE_WAITING:
            self.dropped += 1
            return
        self.queue.append((now, payload, urgent))

    def due(self) -> float:
        due = self.answers[0][0] if self.answers else float("inf")
        if self.queue:
            due = min(due, max(self.free_at, self.queue[0][0]))
        return due

    def clear(self) -> None:
        self.queue.clear()
        self.answers.clear()

    def run(self, now: float) -> list[tuple[bytes, bool]]:
        """The responses to send now, (payload, urgent) each."""
        while self.queue and max(self.free_at, self.queue[0][0]) <= now:
            arrived, payload, urgent = self.queue.popleft()
            start = max(self.free_at, arrived)
            if urgent:
                self.urgent_wait = start - arrived
            self._start(start, payload, urgent)
        out = []
        while self.answers and self.answers[0][0] <= now:
            _, payload, urgent = self.answers.popleft()
            out.append((payload, urgent))
            self.batches += 1
        return out

    def _start(self, start: float, payload: bytes, urgent: bool) -> None:
        try:
            seq, packets = gf.decode_request(payload)
        except gf.FrameError:
            return
        records, line = [], 0.0
        # One hold of the plant's lock for the whole batch: the physics thread holds it
        # while it steps, and waiting for it once per packet was the loop's largest delay.
        with self.segment.emulator.lock:
            for packet in packets:
                try:
                    command = p.decode_command(packet)
                except p.ProtocolError:
                    records.append(gf.Record(gf.RecordStatus.REJECTED))
                    continue
                raw, wire = self.segment.execute(packet, command)
                line += wire
                if not command.wants_reply():
                    records.append(gf.Record(gf.RecordStatus.NO_REPLY))
                elif raw is None:
                    records.append(gf.Record(gf.RecordStatus.TIMEOUT))
                else:
                    records.append(gf.Record(gf.RecordStatus.REPLY, raw))
        self.free_at = start + line
        # The host sees the same timing as if each packet had waited for the one before;
        # a late gateway (fault) delays the answer, not the servos.
        due = self.free_at + self.segment.emulator.faults.answer_delay
        self.answers.append((due, gf.encode_response(seq, records), urgent))


class GatewayEmulator:
    """Serve the emulator's segments on a python-can bus. `open_bus` is called again
    after the bus fails (an unplugged adapter comes back)."""

    def __init__(self, emulator: HandEmulator, open_bus: Callable[[], can.BusABC],
                 fd: bool = False, request_id_base: int = REQUEST_ID_BASE,
                 response_id_base: int = RESPONSE_ID_BASE) -> None:
        self.emulator = emulator
        self._open_bus = open_bus
        self.fd = fd
        self._ids = (request_id_base, response_id_base)
        self.lines = {s: SegmentLine(Segment(emulator, s)) for s in emulator.map.segments}
        self._stop = threading.Event()
        self.link: IsoTpLink | None = None
        self.bus_errors = 0
        self._thread = threading.Thread(target=self._run, daemon=True, name="gateway-can")

    def start(self) -> GatewayEmulator:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        if self.link is not None:
            self.link.bus.shutdown()
            self.link = None

    def _connect(self) -> IsoTpLink:
        link = IsoTpLink(self._open_bus(), fd=self.fd)
        add_segments(link, self.lines, *self._ids, gateway=True)
        return link

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                if self.link is None:
                    self.link = self._connect()
                self._serve(self.link)
            except (BusUnavailable, can.CanError, OSError):
                self.bus_errors += 1
                if self.link is not None:
                    try:
                        self.link.bus.shutdown()
                    except Exception:  # noqa: BLE001 - the adapter is already gone
                        pass
                self.link = None
                time.sleep(0.05)

    def _serve(self, link: IsoTpLink) -> None:
        lines = self.lines
        while not self._stop.is_set():
            if self.emulator.faults.gateway_down:  # powered off: not even flow control
                link.bus.recv(0.002)
                link.reset()
                for line in lines.values():
                    line.clear()
                continue
            wait = min(line.due() for line in lines.values()) - time.monotonic()
            link.poll(min(max(wait, 0.0), IDLE_POLL_S))
            now = time.monotonic()
            for segment, line in lines.items():
                for urgent in (False, True):
                    payload = link.recv((segment, urgent))
                    while payload is not None:
                        line.add(now, payload, urgent)
                        payload = link.recv((segment, urgent))
            with link.batch():  # the answers due together leave in one write
                for segment, line in lines.items():
                    for payload, urgent in line.run(now):
                        link.send((segment, urgent), payload)
