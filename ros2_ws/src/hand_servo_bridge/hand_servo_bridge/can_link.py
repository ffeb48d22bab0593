"""ISO-TP (ISO 15765-2, the `can-isotp` package) endpoints sharing one python-can bus.

One endpoint per RS-485 segment, each with its own CAN ID pair. The endpoints are
can-isotp's thread-free TransportLayerLogic, driven from one loop (`poll`), so many
segments cost no extra threads and a frame is handled as soon as it is read. Used by the
bridge (requests out, responses in) and by the emulated gateway (the other way round).
On a CAN-FD bus the endpoints send 64-byte frames: a message of up to 62 bytes is then a
single frame.
"""

from __future__ import annotations

import collections
import contextlib
import logging
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Hashable, Iterable

import can
import isotp

from hand_servo_bridge.bus import BusUnavailable

# can-isotp logs every abandoned transfer at WARNING; the bridge counts and reports them
# on /diagnostics instead, so only errors are let through.
logging.getLogger("isotp").setLevel(logging.ERROR)
# python-can's socketcand client warns on every TCP read that ends mid-message (normal).
logging.getLogger("can.interfaces.socketcand.socketcand").setLevel(logging.ERROR)

SEND_TIMEOUT_S = 0.2
TIMER_CHECK_S = 0.005  # how often an endpoint that only waits has its ISO-TP timers run
REQUEST_ID_BASE = 0x600   # bridge -> gateway, + segment
RESPONSE_ID_BASE = 0x680  # gateway -> bridge, + segment


URGENT_OFFSET = 0x40      # the urgent (estop) pair of segment s: 0x640 + s / 0x6C0 + s


def segment_ids(segment: int, request_base: int = REQUEST_ID_BASE,
                response_base: int = RESPONSE_ID_BASE, urgent: bool = False) -> tuple[int, int]:
    extra = URGENT_OFFSET if urgent else 0
    return request_base + extra + segment, response_base + extra + segment


def add_segments(link: IsoTpLink, segments: Iterable[int], request_base: int,
                 response_base: int, gateway: bool = False) -> None:
    """Both ID pairs of every segment, keyed (segment, urgent); the gateway's side sends
    on the response IDs."""
    for segment in segments:
        for urgent in (False, True):
            request, response = segment_ids(segment, request_base, response_base, urgent)
            tx, rx = (response, request) if gateway else (request, response)
            link.add((segment, urgent), txid=tx, rxid=rx)


def isotp_params(fd: bool) -> dict[str, Any]:
    """Block size 0 and STmin 0: after one flow control the sender streams the rest (the
    gateway has a 4 KiB buffer per segment, see README)."""
    return {"stmin": 0, "blocksize": 0, "tx_padding": 0xCC, "can_fd": fd,
            "tx_data_length": 64 if fd else 8, "rx_flowcontrol_timeout": 200,
            "rx_consecutive_frame_timeout": 200, "max_frame_size": 4095}


def frame_writer(bus: can.BusABC) -> Callable[[list[can.Message], float], None]:
    """How to put several frames on the bus at once. A socketcand link is TCP: one write
    per frame costs a syscall and a wake-up of the peer each (measured: the bridge's
    largest single cost), while the protocol lets one write carry several
    `< send ... >` commands. The bus of hand_servo_emulator's socketcand server takes a
    list (`send_frames`); python-can's socketcand client gets them as one write through
    its own ASCII encoder and writer; any other interface gets frame after frame."""
    send_frames = getattr(bus, "send_frames", None)
    if callable(send_frames):
        return send_frames
    try:
        from can.interfaces.socketcand import socketcand as scd
    except ImportError:  # pragma: no cover - python-can always ships it
        scd = None
    encode = getattr(scd, "convert_can_message_to_ascii_message", None)
    tcp_send = getattr(bus, "_tcp_send", None)
    if scd is not None and isinstance(bus, scd.SocketCanDaemonBus) and callable(encode) \
            and callable(tcp_send):
        return lambda frames, timeout: tcp_send("".join(encode(m) for m in frames))

    def one_by_one(frames: list[can.Message], timeout: float) -> None:
        for msg in frames:
            bus.send(msg, timeout=timeout)
    return one_by_one


@dataclass
class _Endpoint:
    stack: isotp.TransportLayerLogic
    inbox: collections.deque = field(default_factory=collections.deque)
    processed_at: float = 0.0  # monotonic time of the last stack.process()


class IsoTpLink:
    """Endpoints keyed by a name ((segment, urgent)); `txid` is what this side sends on."""

    def __init__(self, bus: can.BusABC, fd: bool = False) -> None:
        self.bus = bus
        self.fd = fd
        self._by_rxid: dict[int, _Endpoint] = {}
        self._by_key: dict[Hashable, _Endpoint] = {}
        self.lock = threading.RLock()  # one thread may poll while another sends
        self._write = frame_writer(bus)
        # The bus of hand_servo_emulator's socketcand server writes can-isotp's frames as
        # they are (it reads only their ID and data): no can.Message to build per frame.
        self._isotp_frames = bool(getattr(bus, "takes_isotp_frames", False))
        self._outbox: list[can.Message] = []  # frames of this pass, written at its end
        self._held = 0                        # inside batch(): written when it ends
        self.writes = 0
        self.error_frames = 0
        self.frames_in = 0
        self.frames_out = 0

    def add(self, key: Hashable, txid: int, rxid: int) -> None:
        inbox: collections.deque = collections.deque()

        def rxfn() -> isotp.CanMessage | None:
            return inbox.popleft() if inbox else None

        def txfn(msg: isotp.CanMessage) -> None:
            if self._isotp_frames:  # a bus that reads only the ID and the data
                self._send(msg)
                return
            self._send(can.Message(arbitration_id=msg.arbitration_id, data=msg.data,
                                   is_extended_id=msg.is_extended_id, is_fd=msg.is_fd,
                                   bitrate_switch=msg.bitrate_switch))  # valid by construction

        address = isotp.Address(isotp.AddressingMode.Normal_11bits, txid=txid, rxid=rxid)
        stack = isotp.TransportLayerLogic(rxfn, txfn, address, params=isotp_params(self.fd))
        endpoint = _Endpoint(stack, inbox)
        self._by_rxid[rxid] = endpoint
        self._by_key[key] = endpoint

    def _send(self, msg: can.Message) -> None:
        self._outbox.append(msg)  # in order; written at the end of this pass (_flush)

    def _flush(self) -> None:
        if self._held or not self._outbox:
            return
        frames, self._outbox = self._outbox, []
        try:
            # A full transmit queue for 0.2 s (an adapter that stalls: a USB hiccup, a
            # loaded host) is a failure; a shorter stall is only a late frame.
            self._write(frames, SEND_TIMEOUT_S)
            self.frames_out += len(frames)
            self.writes += 1
        except (can.CanError, OSError, ValueError) as exc:
            raise BusUnavailable(f"CAN send failed: {exc}") from exc

    @contextlib.contextmanager
    def batch(self):  # type: ignore[no-untyped-def]
        """Sends inside go out together when the block ends (one write on socketcand)."""
        with self.lock:
            self._held += 1
            try:
                yield self
            finally:
                self._held -= 1
                self._flush()

    def send(self, key: Hashable, payload: bytes) -> None:
        with self.lock:
            self._by_key[key].stack.send(payload)
            self._process()
            self._flush()

    def recv(self, key: Hashable) -> bytes | None:
        stack = self._by_key[key].stack
        return bytes(stack.recv()) if stack.available() else None

    def reset(self, key: Hashable | None = None) -> None:
        """Drop what one endpoint (or every endpoint) is sending or receiving."""
        for k, endpoint in self._by_key.items():
            if key is None or k == key:
                endpoint.inbox.clear()
                endpoint.stack.reset()

    def poll(self, timeout: float) -> None:
        """Read frames for up to `timeout` s (returns at the first batch read) and run
        every endpoint's state machine."""
        try:
            msg = self.bus.recv(timeout)  # blocks outside the lock: senders may go on
            with self.lock:
                while msg is not None:
                    self._dispatch(msg)
                    msg = self.bus.recv(0.0)
                self._process()
                self._flush()
        except (can.CanError, OSError, ValueError) as exc:
            raise BusUnavailable(f"CAN receive failed: {exc}") from exc

    def _dispatch(self, msg: can.Message) -> None:
        if msg.is_error_frame:
            self.error_frames += 1
            return
        if msg.is_remote_frame:
            return
        endpoint = self._by_rxid.get(msg.arbitration_id)
        if endpoint is not None:
            self.frames_in += 1
            endpoint.inbox.append(isotp.CanMessage(
                arbitration_id=msg.arbitration_id, data=bytes(msg.data),
                extended_id=msg.is_extended_id, is_fd=msg.is_fd,
                bitrate_switch=msg.bitrate_switch))

    def _process(self) -> None:
        now = time.monotonic()
        for endpoint in self._by_key.values():
            stack = endpoint.stack
            # The loop is the hot path: an endpoint with no frame in and nothing to send
            # only waits (for a flow control, or the next consecutive frame); only its
            # timeouts (200 ms) can move it, so it is looked at every TIMER_CHECK_S. About
            # half the calls a cycle were such waits.
            if not endpoint.inbox and stack.tx_queue.empty() and stack.tx_state in (
                    stack.TxState.IDLE, stack.TxState.WAIT_FC):
                waiting = (stack.tx_state == stack.TxState.WAIT_FC
                           or stack.rx_state != stack.RxState.IDLE)
                if not waiting or now - endpoint.processed_at < TIMER_CHECK_S:
                    continue
            endpoint.processed_at = now
            stack.process()
            while endpoint.inbox:  # a frame that arrived mid-process
                stack.process()

    def busy(self) -> bool:
        return any(e.stack.transmitting() for e in self._by_key.values())


def wait_until(link: IsoTpLink, done: Callable[[], bool], deadline: float,
               slice_s: float = 0.002) -> bool:
    while not done():
        left = deadline - time.monotonic()
        if left <= 0:
            return False
        link.poll(min(slice_s, left))
    return True
