"""The emulated servos on RS-485 lines without a gateway: one pseudo-terminal per segment.

Each line's thread reads the host's bytes, finds command packets in them (noise and all),
and answers after the return delay, at the baud rate's pace, like the servos on that line.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

from hand_servo_bridge import protocol as p
from hand_servo_emulator.emulator import HandEmulator, Segment
from hand_servo_emulator.pty_port import PtyPort


class SerialLineEmulator:
    def __init__(self, emulator: HandEmulator, segment: int, path: str | Path) -> None:
        self.segment = Segment(emulator, segment)
        self.port = PtyPort(path)
        self._stop = threading.Event()
        self.packets = 0
        self._thread = threading.Thread(target=self._run, daemon=True,
                                        name=f"rs485-segment-{segment}")

    def start(self) -> SerialLineEmulator:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.port.close()

    def _run(self) -> None:
        parser = p.StreamParser(replies=False)
        while not self._stop.is_set():
            if not self.port.plugged:
                time.sleep(0.01)
                parser.clear()
                continue
            try:
                chunk = self.port.read(0.01)
            except OSError:
                time.sleep(0.01)
                continue
            for command in parser.feed(chunk):
                if not isinstance(command, p.Command):
                    continue
                self.packets += 1
                start = time.monotonic()
                raw, line = self.segment.execute(command.encode())
                request_time = p.wire_time_s(len(command.encode()), self.segment.baud)
                if raw:
                    # the reply starts after the request's own wire time and return delay
                    ready = start + request_time + self.segment.return_delay
                    while time.monotonic() < ready:
                        time.sleep(0.0001)
                    try:
                        self.port.write(raw)
                    except OSError:
                        break
                    done = start + line
                    while time.monotonic() < done:  # the line is busy until the reply ends
                        time.sleep(0.0001)
