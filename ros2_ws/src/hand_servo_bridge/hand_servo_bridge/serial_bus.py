"""The `serial` transport: RS-485 through USB adapters (pyserial), one port per segment,
for a bench without the gateway. Segments run in parallel (a thread per port)."""

from __future__ import annotations

import termios
import time
from concurrent.futures import ThreadPoolExecutor

import serial

from hand_servo_bridge import protocol as p
from hand_servo_bridge.bus import BusUnavailable, Result, ServoBus, interpret, reply_time_s

REPLY_MARGIN_S = 0.010  # USB adapters add 1-16 ms (FTDI latency timer) each way


class SerialServoBus(ServoBus):
    def __init__(self, ports: dict[int, str], baud: int = 115200,
                 return_delay_index: int = 0) -> None:
        self.ports = dict(ports)
        self.n_segments = len(self.ports)
        self.baud = baud
        self.return_delay_index = return_delay_index
        self._open: dict[int, serial.Serial] = {}
        self._pool = ThreadPoolExecutor(max_workers=max(1, len(self.ports)),
                                        thread_name_prefix="rs485")
        self.open_error = ""
        try:
            self.reopen()
        except BusUnavailable as exc:  # not plugged in yet: the bridge reopens it later
            self.open_error = str(exc)

    @property
    def description(self) -> str:
        return f"RS-485 {', '.join(self.ports.values())} at {self.baud} baud"

    def reopen(self) -> None:
        self.close()
        try:
            for segment, path in self.ports.items():
                self._open[segment] = serial.Serial(path, self.baud, timeout=0.0005,
                                                    write_timeout=0.1)
        except (serial.SerialException, OSError, ValueError) as exc:
            self.close()
            raise BusUnavailable(f"cannot open serial port: {exc}") from exc

    def close(self) -> None:
        for port in self._open.values():
            try:
                port.close()
            except Exception:  # noqa: BLE001 - an unplugged adapter may fail to close
                pass
        self._open = {}

    def transact(self, batches: dict[int, list[bytes]], timeout: float) -> dict[int, list[Result]]:
        if not self._open:
            raise BusUnavailable("serial ports are closed")
        futures = {s: self._pool.submit(self._run, self._open[s], packets)
                   for s, packets in batches.items() if s in self._open}
        out: dict[int, list[Result]] = {}
        for segment, future in futures.items():
            try:
                out[segment] = future.result()
            except (serial.SerialException, OSError, termios.error) as exc:
                raise BusUnavailable(f"serial port failed: {exc}") from exc
        return out

    def _run(self, port: serial.Serial, packets: list[bytes]) -> list[Result]:
        results = []
        for packet in packets:
            port.reset_input_buffer()
            port.write(packet)
            command = p.decode_command(packet)
            if not command.wants_reply():
                # the line is busy while the packet is on it
                time.sleep(p.wire_time_s(len(packet), self.baud))
                results.append(interpret(packet, b""))
                continue
            deadline = time.monotonic() + p.wire_time_s(len(packet), self.baud) + reply_time_s(
                command, self.baud, self.return_delay_index) + REPLY_MARGIN_S
            raw = bytearray()
            parser = p.StreamParser(expect_ack=command.reply_request == p.ReplyRequest.ACK)
            while time.monotonic() < deadline:
                chunk = port.read(256)
                if chunk:
                    raw += chunk
                    if any(p.matches(command, x) for x in parser.feed(chunk)):
                        break
            results.append(interpret(packet, bytes(raw)))
        return results
