"""Services over rmw_cyclonedds' request/reply topics (rq/<name>Request, rr/<name>Reply).

Each sample is the CDR message with a 16-byte header in front: uint64 client guid,
int64 sequence number, as rmw_cyclonedds_cpp puts it.
"""

from __future__ import annotations

import struct
import time
from typing import Any, Callable

from cyclonedds.qos import Policy

from hand_runtime import messages, names
from hand_runtime.qos import qos_profile_services_default

_HEADER = struct.Struct("<Qq")
_ENCAP = b"\x00\x01\x00\x00"


def _srv_name(srv_type: Any) -> str:
    name = getattr(srv_type, "__srvtype__", None)
    if name is None:
        raise TypeError(f"{srv_type!r} is not a service type (use hand_runtime.srv_type)")
    return name


def pack(guid: int, seq: int, msg: Any) -> bytes:
    return _ENCAP + _HEADER.pack(guid, seq) + messages.serialize(msg)[4:]


def unpack(data: bytes, ros_type: str) -> tuple[int, int, Any]:
    guid, seq = _HEADER.unpack_from(data, 4)
    return guid, seq, messages.deserialize(data[:4] + data[20:], ros_type)


class Future:
    """rclpy.task.Future, for the single-threaded executor."""

    def __init__(self) -> None:
        self._done = False
        self._result: Any = None
        self._callbacks: list[Callable[["Future"], None]] = []

    def done(self) -> bool:
        return self._done

    def result(self) -> Any:
        return self._result

    def set_result(self, result: Any) -> None:
        self._result, self._done = result, True
        for callback in self._callbacks:
            callback(self)

    def add_done_callback(self, callback: Callable[["Future"], None]) -> None:
        if self._done:
            callback(self)
        else:
            self._callbacks.append(callback)

    def cancel(self) -> None:
        self._done = True


def _open(node: Any, srv_type: Any, name: str, server: bool, endpoint_id: str) -> tuple:
    """(request type, response type, reader, writer) of a server or a client: a server
    reads requests and writes replies, a client the reverse."""
    base = _srv_name(srv_type)
    req_type, resp_type = base + "_Request", base + "_Response"
    request_topic, reply_topic = names.dds_service_topics(name)
    extra = f"{'serviceid' if server else 'clientid'}={endpoint_id};"
    qos = qos_profile_services_default
    reads = (request_topic, req_type) if server else (reply_topic, resp_type)
    writes = (reply_topic, resp_type) if server else (request_topic, req_type)
    reader = node._reader(*reads, qos, header=True, extra=extra)
    writer = node._writer(*writes, qos, header=True, extra=extra)
    return req_type, resp_type, reader, writer


class Service:
    def __init__(self, node: Any, srv_type: Any, name: str,
                 callback: Callable[[Any, Any], Any], service_id: str) -> None:
        self.srv_type = srv_type
        self.srv_name = name
        self.callback = callback
        self._req_type, self._resp_type, self._reader, self._writer = _open(
            node, srv_type, name, True, service_id)
        self._logger = node.get_logger()

    def dispatch(self) -> int:
        samples = self._reader.take()
        for data, info in samples:
            guid, seq, request = unpack(data, self._req_type)
            response = self.callback(request, self.srv_type.Response())
            if response is None:
                self._logger.error(f"service '{self.srv_name}' callback returned None")
                continue
            self._wait_for_reply_reader(info.publication_handle)
            self._writer.write(pack(guid, seq, response))
        return len(samples)

    def _wait_for_reply_reader(self, request_writer: int) -> bool:
        """Wait (up to 100 ms, as rmw_cyclonedds' rmw_send_response does) until our reply
        writer has matched the caller's reply reader: a client that called as soon as
        it saw our request reader may not be matched the other way yet, and a reply
        written before that match is lost. Callers without a clientid are answered at
        once."""
        client_id = _user_data_value(
            self._reader.reader.get_matched_publication_data(request_writer), "clientid")
        if client_id is None:
            return True
        deadline = time.monotonic() + REPLY_READER_WAIT_S
        while True:
            for handle in self._writer.writer.get_matched_subscriptions():
                endpoint = self._writer.writer.get_matched_subscription_data(handle)
                if _user_data_value(endpoint, "clientid") == client_id:
                    return True
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.001)


REPLY_READER_WAIT_S = 0.1


def _user_data_value(endpoint: Any, key: str) -> str | None:
    """`key=value;` from an endpoint's QoS user data (None when absent)."""
    if endpoint is None:
        return None
    for policy in endpoint.qos:
        if isinstance(policy, Policy.Userdata):
            for item in bytes(policy.data).decode(errors="replace").split(";"):
                name, _, value = item.partition("=")
                if name.strip() == key:
                    return value
    return None


class Client:
    def __init__(self, node: Any, srv_type: Any, name: str, client_id: str) -> None:
        self.srv_type = srv_type
        self.srv_name = name
        self._req_type, self._resp_type, self._reader, self._writer = _open(
            node, srv_type, name, False, client_id)
        self._guid = self._writer.instance_handle & 0xFFFF_FFFF_FFFF_FFFF  # header field is uint64
        self._seq = 0
        self._pending: dict[int, Future] = {}

    def service_is_ready(self) -> bool:
        return self._writer.matched_count() > 0 and self._reader.matched_count() > 0

    def wait_for_service(self, timeout_sec: float | None = None) -> bool:
        deadline = None if timeout_sec is None else time.monotonic() + timeout_sec
        while not self.service_is_ready():
            if deadline is not None and time.monotonic() >= deadline:
                return False
            time.sleep(0.01)
        return True

    def call_async(self, request: Any) -> Future:
        self._seq += 1
        future = Future()
        self._pending[self._seq] = future
        self._writer.write(pack(self._guid, self._seq, request))
        return future

    def call(self, request: Any, timeout_sec: float | None = None) -> Any:
        """Send and wait for the reply here (no executor needed); None on timeout."""
        future = self.call_async(request)
        deadline = None if timeout_sec is None else time.monotonic() + timeout_sec
        while not future.done():
            if deadline is not None and time.monotonic() >= deadline:
                self._pending.pop(self._seq, None)
                return None
            if not self.dispatch():
                time.sleep(0.001)
        return future.result()

    def dispatch(self) -> int:
        samples = self._reader.take()
        for data, _info in samples:
            guid, seq, response = unpack(data, self._resp_type)
            if guid != self._guid:
                continue  # a reply to another client on the same service
            future = self._pending.pop(seq, None)
            if future is not None:
                future.set_result(response)
        return len(samples)
