"""The `can` transport: Futaba packets to the forearm gateway over any python-can interface.

Each segment's batch is one ISO-TP message on that segment's request ID; the gateway runs
the packets on its RS-485 line and answers with one message of records (gateway_frames).
All segments' requests go out before any response is awaited, so segments overlap.
"""

from __future__ import annotations

import time
from typing import Any, Callable

import can

from hand_servo_bridge import gateway_frames as gf
from hand_servo_bridge.bus import BusUnavailable, Outcome, Result, ServoBus, interpret, lost
from hand_servo_bridge.can_link import (
    REQUEST_ID_BASE, RESPONSE_ID_BASE, IsoTpLink, add_segments, wait_until,
)


class CanServoBus(ServoBus):
    max_pipeline = 4  # the gateway queues four requests behind the one on its line (README)

    def __init__(self, segments: list[int], open_bus: Callable[[], can.BusABC],
                 fd: bool = False, request_id_base: int = REQUEST_ID_BASE,
                 response_id_base: int = RESPONSE_ID_BASE, name: str = "can") -> None:
        self.segments = list(segments)
        self.n_segments = len(self.segments)
        self._open_bus = open_bus
        self.fd = fd
        self._ids = (request_id_base, response_id_base)
        self._name = name
        self._seq = 0
        self.link: IsoTpLink | None = None
        self.stale_responses = 0
        self._answers: dict[tuple[int, int], bytes] = {}
        self._heard: dict[int, float] = {}
        self.open_error = ""
        try:
            self.reopen()
        except BusUnavailable as exc:  # not plugged in yet: the bridge reopens it later
            self.open_error = str(exc)

    @classmethod
    def from_config(cls, segments: list[int], interface: str, channel: str,
                    fd: bool = False, bitrate: int | None = None,
                    options: dict[str, Any] | None = None, **kwargs: Any) -> CanServoBus:
        """Any python-can interface: socketcan, slcan, pcan, kvaser, socketcand, virtual..."""
        config: dict[str, Any] = {"interface": interface, "channel": channel, "fd": fd}
        if bitrate:
            config["bitrate"] = bitrate
        config.update(options or {})
        if interface in ("slcan", "socketcand"):
            config.pop("fd", None)
        if interface == "slcan":
            config.setdefault("sleep_after_open", 0.0)

        def open_bus() -> can.BusABC:
            return can.Bus(**config)

        return cls(segments, open_bus, fd=fd, name=f"{interface}:{channel}", **kwargs)

    @property
    def description(self) -> str:
        return f"CAN{'-FD' if self.fd else ''} {self._name}"

    def reopen(self) -> None:
        self.close()
        try:
            bus = self._open_bus()
        except (can.CanError, OSError, ValueError) as exc:
            raise BusUnavailable(f"cannot open CAN bus {self._name}: {exc}") from exc
        link = IsoTpLink(bus, fd=self.fd)
        add_segments(link, self.segments, *self._ids)
        self.link = link

    def close(self) -> None:
        if self.link is not None:
            try:
                self.link.bus.shutdown()
            except Exception:  # noqa: BLE001 - a dead adapter may fail to close; it is gone
                pass
            self.link = None

    def transact(self, batches: dict[int, list[bytes]], timeout: float) -> dict[int, list[Result]]:
        return self.collect(self.submit(batches), timeout)

    def submit(self, batches: dict[int, list[bytes]], urgent: bool = False) -> object:
        """Send every segment's batch now. The gateway queues a batch that arrives while
        the one before is still on its line, so a caller may submit the next batches before
        collecting this one: the line never waits for CAN or for the host. An urgent batch
        (the segment's urgent ID pair) makes the gateway drop what waits in the segment's
        queue, which is then never answered, and run it next."""
        link = self.link
        if link is None:
            raise BusUnavailable("CAN bus is closed")
        self._seq = (self._seq + 1) & 0xFF
        pending = {s: packets for s, packets in batches.items() if packets}
        with link.batch():  # every segment's first frames in one write
            for segment, packets in pending.items():
                link.send((segment, urgent), gf.encode_request(self._seq, packets))
        return self._seq, pending, {s: [] for s in batches}, urgent

    def collect(self, token: object, timeout: float) -> dict[int, list[Result]]:
        link = self.link
        if link is None:
            raise BusUnavailable("CAN bus is closed")
        seq, pending, results, urgent = token  # type: ignore[misc]

        def collect() -> bool:
            self._drain(link)
            return all((s, seq) in self._answers for s in pending)

        wait_until(link, collect, time.monotonic() + timeout)
        self._check_bus_off(link)
        for segment, packets in pending.items():
            payload = self._answers.pop((segment, seq), None)
            if payload is None:  # do not let a half-sent message block the next
                link.reset((segment, urgent))
            results[segment] = self._results(packets, payload)
        # Anything older than this batch will never be wanted.
        for key in [k for k in self._answers if (seq - k[1]) & 0xFF < 128 and k[1] != seq]:
            del self._answers[key]
            self.stale_responses += 1
        return results

    def last_heard(self, segment: int) -> float:
        return self._heard.get(segment, float("-inf"))

    @staticmethod
    def _check_bus_off(link: IsoTpLink) -> None:
        """Interfaces that know their controller state (pcan, kvaser, socketcan with
        error frames, ...) report bus-off as BusState.ERROR: reopen the bus then."""
        try:
            state = link.bus.state
        except (NotImplementedError, can.CanError, OSError):
            return
        if state == can.BusState.ERROR:
            raise BusUnavailable("CAN controller is bus-off (error passive or worse)")

    def _drain(self, link: IsoTpLink) -> None:
        for segment in self.segments:
            for key in ((segment, False), (segment, True)):
                payload = link.recv(key)
                while payload is not None:
                    self._heard[segment] = time.monotonic()
                    if payload:
                        self._answers[(segment, payload[0])] = payload
                    payload = link.recv(key)

    @staticmethod
    def _results(packets: list[bytes], payload: bytes | None) -> list[Result]:
        if payload is None:
            return lost(packets)
        try:
            _, records = gf.decode_response(payload)
        except gf.FrameError:
            return lost(packets)
        out = []
        for i, packet in enumerate(packets):
            if i >= len(records):
                out.extend(lost(packets[i:]))
                break
            record = records[i]
            if record.status == gf.RecordStatus.REJECTED:
                out.append(Result(interpret(packet, b"").command, Outcome.REJECTED))
            else:
                out.append(interpret(packet, record.raw))
        return out
