"""The forearm gateway, emulated: CAN (ISO-TP) on one side, the emulator's RS-485 segments
on the other, behaving as the README's gateway spec says.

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
    REQUEST_ID_BASE, RESPONSE_ID_BASE, IsoTpLink, segment_ids,
)
from hand_servo_bridge.emulator import HandEmulator, Segment

IDLE_POLL_S = 0.005  # longest wait for CAN frames when no line has anything due


class SegmentLine:
    """One RS-485 line's queue and clock. `run(now)` starts the next batch once the line
    is free and hands out the answer that is due; `due()` says when to call it again."""

    def __init__(self, segment: Segment) -> None:
        self.segment = segment
        self.queue: collections.deque[tuple[float, bytes]] = collections.deque()
        self.free_at = float("-inf")  # monotonic time the line finishes what it was given
        self.answer: tuple[float, bytes] | None = None  # (due at, response payload)
        self.batches = 0

    def due(self) -> float:
        if self.answer is not None:
            return self.answer[0]
        return max(self.free_at, self.queue[0][0]) if self.queue else float("inf")

    def clear(self) -> None:
        self.queue.clear()
        self.answer = None

    def run(self, now: float) -> bytes | None:
        """The response to send now, if one is due."""
        out = None
        if self.answer is not None and self.answer[0] <= now:
            out, self.answer = self.answer[1], None
            self.batches += 1
        if self.answer is None and self.queue and max(self.free_at, self.queue[0][0]) <= now:
            arrived, payload = self.queue.popleft()
            self._start(max(self.free_at, arrived), payload)
        return out

    def _start(self, start: float, payload: bytes) -> None:
        try:
            seq, packets = gf.decode_request(payload)
        except gf.FrameError:
            return
        records, line = [], 0.0
        for packet in packets:
            try:
                command = p.decode_command(packet)
            except p.ProtocolError:
                records.append(gf.Record(gf.RecordStatus.REJECTED))
                continue
            raw, wire = self.segment.execute(packet)
            line += wire
            if not command.wants_reply():
                records.append(gf.Record(gf.RecordStatus.NO_REPLY))
            elif raw is None:
                records.append(gf.Record(gf.RecordStatus.TIMEOUT))
            else:
                records.append(gf.Record(gf.RecordStatus.REPLY, raw))
        self.free_at = start + line
        # The host sees the same timing as if each packet had waited for the one before.
        due = self.free_at + self.segment.emulator.faults.answer_delay
        self.answer = (due, gf.encode_response(seq, records))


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
        for segment in self.lines:
            request, response = segment_ids(segment, *self._ids)
            link.add(segment, txid=response, rxid=request)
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
                payload = link.recv(segment)
                while payload is not None:
                    line.queue.append((now, payload))
                    payload = link.recv(segment)
            with link.batch():  # the answers due together leave in one write
                for segment, line in lines.items():
                    answer = line.run(now)
                    if answer is not None:
                        link.send(segment, answer)
