"""Pseudo-terminals that stand in for USB adapters: an slcan CAN adapter, or an RS-485 port.

The emulator holds the master side; the bridge opens the slave by a fixed path (a symlink
that this module keeps pointing at the current pty), exactly as it would open
/dev/ttyACM0. `unplug()` closes the pty and removes the path, as pulling the cable
would; `plug()` makes a fresh one at the same path.
"""

from __future__ import annotations

import os
import select
import threading
import time
import tty
from pathlib import Path
from typing import Any

import can
from can.util import len2dlc


class PtyPort:
    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.master: int | None = None
        self._slave: int | None = None
        self.lock = threading.Lock()
        self.generation = 0
        self.closed = False  # closed for good: a replug that comes late must not relink
        self.plug()

    @property
    def plugged(self) -> bool:
        return self.master is not None

    def plug(self) -> None:
        with self.lock:
            if self.master is not None or self.closed:
                return
            master, slave = os.openpty()
            tty.setraw(slave)
            tty.setraw(master)
            self.path.parent.mkdir(parents=True, exist_ok=True)
            tmp = self.path.with_name(self.path.name + ".new")
            if tmp.is_symlink() or tmp.exists():
                tmp.unlink()
            tmp.symlink_to(os.ttyname(slave))
            os.replace(tmp, self.path)
            self.master, self._slave = master, slave
            self.generation += 1

    def unplug(self) -> None:
        with self.lock:
            if self.path.is_symlink():
                self.path.unlink()
            for fd in (self.master, self._slave):
                if fd is not None:
                    try:
                        os.close(fd)
                    except OSError:
                        pass
            self.master = self._slave = None

    def read(self, timeout: float) -> bytes:
        """Bytes from the host (b"" on timeout); OSError when unplugged."""
        fd = self.master
        if fd is None:
            raise OSError("pty unplugged")
        ready, _, _ = select.select([fd], [], [], timeout)
        if not ready:
            return b""
        try:
            return os.read(fd, 4096)
        except OSError as exc:  # EIO: the host side is not open (yet): not an unplug
            if exc.errno == 5:
                time.sleep(timeout)
                return b""
            raise

    def write(self, data: bytes) -> None:
        fd = self.master
        if fd is None:
            raise OSError("pty unplugged")
        os.write(fd, data)

    def close(self) -> None:
        with self.lock:
            self.closed = True
        self.unplug()


class SlcanDeviceBus(can.BusABC):
    """The adapter's side of slcan (Lawicel ASCII) on a PtyPort, as a python-can bus: the
    host's frames come out of recv(), send() gives the host frames. Answers the host's
    set-up commands (O, C, S<n>, Y<n>, V, N) the way common adapters do."""

    def __init__(self, port: PtyPort, **kwargs: Any) -> None:
        self.port = port
        self._generation = port.generation
        self._buffer = bytearray()
        self._frames: list[can.Message] = []
        self.channel_info = f"slcan device on {port.path}"
        super().__init__(channel=str(port.path), **kwargs)

    def _check(self) -> None:
        if not self.port.plugged or self.port.generation != self._generation:
            raise can.CanOperationError("slcan pty was unplugged")

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        self._check()
        deadline = time.monotonic() + (timeout or 0.0)
        while not self._frames:
            try:
                chunk = self.port.read(max(0.0, deadline - time.monotonic()))
            except OSError as exc:
                raise can.CanOperationError(str(exc)) from exc
            self._buffer += chunk
            while b"\r" in self._buffer:
                line, _, rest = bytes(self._buffer).partition(b"\r")
                self._buffer = bytearray(rest)
                self._line(line.decode("ascii", "replace"))
            if time.monotonic() >= deadline:
                break
        return (self._frames.pop(0) if self._frames else None), False

    def _line(self, line: str) -> None:
        if not line:
            return
        kind = line[0]
        try:
            if kind in "tT":
                n = 3 if kind == "t" else 8
                dlc = int(line[1 + n])
                self._frames.append(can.Message(
                    arbitration_id=int(line[1:1 + n], 16), is_extended_id=kind == "T",
                    data=bytes.fromhex(line[2 + n:2 + n + 2 * dlc]), timestamp=time.time()))
            elif kind in "dDbB":
                n = 3 if kind in "db" else 8
                from can.util import dlc2len
                size = dlc2len(int(line[1 + n], 16))
                self._frames.append(can.Message(
                    arbitration_id=int(line[1:1 + n], 16), is_extended_id=kind in "DB",
                    is_fd=True, bitrate_switch=kind in "bB",
                    data=bytes.fromhex(line[2 + n:2 + n + 2 * size]), timestamp=time.time()))
            elif kind == "V":
                self._reply("V1013")
            elif kind == "N":
                self._reply("NEMU1")
            else:  # O, C, L, S<n>, Y<n>, F...: accepted
                self._reply("")
        except (ValueError, IndexError):
            self._reply("\a", terminate=False)

    def _reply(self, text: str, terminate: bool = True) -> None:
        try:
            self.port.write(text.encode() + (b"\r" if terminate else b""))
        except OSError:
            pass

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._check()
        ident = f"{msg.arbitration_id:08X}" if msg.is_extended_id else f"{msg.arbitration_id:03X}"
        if msg.is_fd:
            kind = ("B" if msg.is_extended_id else "b") if msg.bitrate_switch else (
                "D" if msg.is_extended_id else "d")
            line = f"{kind}{ident}{len2dlc(len(msg.data)):X}{bytes(msg.data).hex().upper()}"
        else:
            kind = "T" if msg.is_extended_id else "t"
            line = f"{kind}{ident}{len(msg.data):d}{bytes(msg.data).hex().upper()}"
        try:
            self.port.write(line.encode() + b"\r")
        except OSError as exc:
            raise can.CanOperationError(str(exc)) from exc

    def shutdown(self) -> None:
        super().shutdown()
