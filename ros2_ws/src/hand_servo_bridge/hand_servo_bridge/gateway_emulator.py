"""The forearm gateway, emulated: CAN (ISO-TP) on one side, the emulator's RS-485 segments
on the other, behaving as the README's gateway spec says.

One thread owns the CAN link (frames in and out); one worker per segment runs its batches
on the line in real time (wire time at the baud rate, return delay, reply time), so
segments overlap exactly as separate RS-485 transceivers would.
"""

from __future__ import annotations

import queue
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


def _sleep_until(deadline: float) -> None:
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return
        time.sleep(left if left > 0.002 else left * 0.5 if left > 0.0002 else 0)


class SegmentWorker:
    def __init__(self, segment: Segment, send: Callable[[int, bytes], None]) -> None:
        self.segment = segment
        self.send = send
        self.inbox: queue.Queue[bytes | None] = queue.Queue()
        self.batches = 0
        self.thread = threading.Thread(target=self._run, daemon=True,
                                       name=f"gateway-segment-{segment.segment}")
        self.thread.start()

    def _run(self) -> None:
        while True:
            payload = self.inbox.get()
            if payload is None:
                return
            try:
                seq, packets = gf.decode_request(payload)
            except gf.FrameError:
                continue
            line_free = time.monotonic()
            records = []
            for packet in packets:
                try:
                    command = p.decode_command(packet)
                except p.ProtocolError:
                    records.append(gf.Record(gf.RecordStatus.REJECTED))
                    continue
                raw, line = self.segment.execute(packet)
                line_free += line
                if not command.wants_reply():
                    records.append(gf.Record(gf.RecordStatus.NO_REPLY))
                elif raw is None:
                    records.append(gf.Record(gf.RecordStatus.TIMEOUT))
                else:
                    records.append(gf.Record(gf.RecordStatus.REPLY, raw))
            # The answer leaves when the line would have carried the last reply: the host
            # sees the same timing as if each packet had waited for the one before.
            _sleep_until(line_free + self.segment.emulator.faults.answer_delay)
            self.batches += 1
            self.send(self.segment.segment, gf.encode_response(seq, records))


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
        self.workers = {s: SegmentWorker(Segment(emulator, s), self._queue_response)
                        for s in emulator.map.segments}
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
        for w in self.workers.values():
            w.inbox.put(None)
        if self.link is not None:
            self.link.bus.shutdown()
            self.link = None

    def _queue_response(self, segment: int, payload: bytes) -> None:
        link = self.link
        if link is None or self.emulator.faults.gateway_down:
            return
        try:
            link.send(segment, payload)  # straight out: the link's lock orders the frames
        except BusUnavailable:
            pass  # the link thread sees the failed bus and reconnects

    def _connect(self) -> IsoTpLink:
        link = IsoTpLink(self._open_bus(), fd=self.fd)
        for segment in self.workers:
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
        while not self._stop.is_set():
            if self.emulator.faults.gateway_down:  # powered off: not even flow control
                link.bus.recv(0.002)
                link.reset()
                continue
            link.poll(0.005)
            for segment, worker in self.workers.items():
                payload = link.recv(segment)
                while payload is not None:
                    if not self.emulator.faults.gateway_down:
                        worker.inbox.put(payload)
                    payload = link.recv(segment)
