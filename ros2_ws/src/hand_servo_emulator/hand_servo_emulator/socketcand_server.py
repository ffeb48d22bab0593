"""A minimal socketcand server (raw mode) on 127.0.0.1, so python-can's `socketcand`
interface reaches the emulated gateway in another process over TCP.

Only what python-can's client uses: `< hi >`, `< open <bus> >` -> `< ok >`,
`< rawmode >` -> `< ok >`, then `< send ID LEN B0 B1 ... >` from the client and
`< frame ID SECONDS.USEC HEXDATA >` to it. Classic CAN only (socketcand has no CAN-FD).
It listens on loopback only: the emulator is never reachable from another machine.
"""

from __future__ import annotations

import select
import socket
import threading
import time
from typing import Any

import can

LOOPBACK = "127.0.0.1"


class SocketcandServer:
    """Accepts one client at a time; `bus()` is the gateway's side as a python-can bus."""

    def __init__(self, port: int = 0, bus_name: str = "can0") -> None:
        self.listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.listener.bind((LOOPBACK, port))
        self.listener.listen(1)
        self.port = self.listener.getsockname()[1]
        self.bus_name = bus_name
        self.client: socket.socket | None = None
        self.generation = 0
        self.unplugged_until = 0.0  # refuse clients until then (an unplugged adapter)
        self.lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._accept, daemon=True, name="socketcand")
        self._thread.start()

    def _accept(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self.listener], [], [], 0.1)
            if not ready:
                continue
            try:
                conn, _ = self.listener.accept()
                if time.monotonic() < self.unplugged_until:
                    conn.close()
                    continue
                conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                conn.settimeout(2.0)
                conn.sendall(b"< hi >")
                self._expect(conn, b"< open ")
                conn.sendall(b"< ok >")
                self._expect(conn, b"< rawmode >")
                conn.sendall(b"< ok >")
                conn.settimeout(None)
            except OSError:
                continue
            with self.lock:
                if self.client is not None:
                    self.client.close()
                self.client = conn
                self.generation += 1

    @staticmethod
    def _expect(conn: socket.socket, prefix: bytes) -> None:
        data = conn.recv(256)
        if not data.startswith(prefix):
            raise OSError(f"socketcand handshake: expected {prefix!r}, got {data!r}")

    def unplug(self, seconds: float) -> None:
        self.unplugged_until = time.monotonic() + seconds
        self.drop_client()

    def drop_client(self) -> None:
        """The client's socket closes (it went away, or the adapter was unplugged)."""
        with self.lock:
            if self.client is not None:
                try:
                    self.client.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
                self.client.close()
                self.client = None

    def bus(self) -> SocketcandServerBus:
        return SocketcandServerBus(self)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        self.drop_client()
        self.listener.close()


class SocketcandServerBus(can.BusABC):
    """Frames the client sent come out of recv(); send() gives the client a frame. With
    no client connected, recv() just waits and send() drops the frame (no bus, no ack)."""

    def __init__(self, server: SocketcandServer, **kwargs: Any) -> None:
        self.server = server
        self._buffer = b""
        self._frames: list[can.Message] = []
        self._generation = -1
        self.channel_info = f"socketcand server on {LOOPBACK}:{server.port}"
        super().__init__(channel=server.bus_name, **kwargs)

    def _client(self) -> socket.socket | None:
        client = self.server.client
        if self.server.generation != self._generation:
            self._generation, self._buffer = self.server.generation, b""
        return client

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        deadline = time.monotonic() + (timeout or 0.0)
        while not self._frames:
            client = self._client()
            left = max(0.0, deadline - time.monotonic())
            if client is None:
                time.sleep(min(left, 0.01))
            else:
                try:
                    ready, _, _ = select.select([client], [], [], left)
                    chunk = client.recv(65536) if ready else b""
                    if ready and not chunk:
                        self.server.drop_client()
                except (OSError, ValueError):
                    self.server.drop_client()
                    chunk = b""
                self._parse(chunk)
            if time.monotonic() >= deadline:
                break
        return (self._frames.pop(0) if self._frames else None), False

    def _parse(self, chunk: bytes) -> None:
        self._buffer += chunk
        while True:
            start, end = self._buffer.find(b"<"), self._buffer.find(b">")
            if start < 0 or end < 0:
                return
            text = self._buffer[start + 1:end].decode("ascii", "replace").split()
            self._buffer = self._buffer[end + 1:]
            if len(text) >= 3 and text[0] == "send":
                try:
                    ident, length = int(text[1], 16), int(text[2], 16)
                    data = bytes(int(b, 16) for b in text[3:3 + length])
                except ValueError:
                    continue
                self._frames.append(can.Message(arbitration_id=ident, data=data,
                                                is_extended_id=len(text[1]) > 3,
                                                timestamp=time.time()))

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.send_frames([msg], timeout)

    takes_isotp_frames = True  # send_frames reads only arbitration_id, is_extended_id, data

    def send_frames(self, frames: list[can.Message], timeout: float | None = None) -> None:
        """Several frames in one TCP write (socketcand's stream allows it); any frame with
        `arbitration_id`, `is_extended_id` and `data` (can.Message, isotp.CanMessage)."""
        client = self._client()
        if client is None:
            return
        stamp = f"{time.time():.6f}"
        text = "".join(
            f"< frame {m.arbitration_id:08X} {stamp} {bytes(m.data).hex().upper()} >"
            if m.is_extended_id else
            f"< frame {m.arbitration_id:03X} {stamp} {bytes(m.data).hex().upper()} >"
            for m in frames)
        try:
            client.sendall(text.encode("ascii"))
        except OSError:
            self.server.drop_client()
