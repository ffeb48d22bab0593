"""Shared pieces of the launch system tests: a probe node that timestamps what arrives."""

from __future__ import annotations

import os
import re
import sys
import threading
import time
from collections import defaultdict
from typing import Any

import hand_runtime as rt

HAND = os.path.join(os.path.dirname(sys.executable), "hand")  # the console script


class Probe:
    """A node in the test process that subscribes to topics and keeps each message's
    arrival time (monotonic), spun in a thread of its own so arrivals are stamped when
    they come, not when a test looks."""

    def __init__(self, name: str) -> None:
        rt.init(args=[])
        self.node = rt.Node(name)
        self.arrivals: dict[str, list[tuple[float, Any]]] = defaultdict(list)
        self._lock = threading.Lock()
        self._running = True
        self._thread = threading.Thread(target=self._spin, daemon=True)

    def watch(self, topic: str, type_name: str, keep: bool = False) -> None:
        # Volatile and reliable: matches volatile and transient-local writers alike.
        qos = rt.QoSProfile(depth=100, reliability=rt.ReliabilityPolicy.RELIABLE,
                            durability=rt.DurabilityPolicy.VOLATILE)

        def on_message(msg: Any) -> None:
            with self._lock:
                self.arrivals[topic].append((time.monotonic(), msg if keep else None))

        self.node.create_subscription(rt.msg_type(type_name), topic, on_message, qos)

    def start(self) -> "Probe":
        self._thread.start()
        return self

    def _spin(self) -> None:
        while self._running:
            rt.spin_once(self.node, timeout_sec=0.002)

    def times(self, topic: str, since: float = 0.0) -> list[float]:
        with self._lock:
            return [t for t, _ in self.arrivals[topic] if t >= since]

    def messages(self, topic: str, since: float = 0.0) -> list[Any]:
        with self._lock:
            return [m for t, m in self.arrivals[topic] if t >= since]

    def rate(self, topic: str, window: float) -> float:
        """Messages per second over the last ``window`` seconds (waits that long)."""
        start = time.monotonic()
        time.sleep(window)
        return len(self.times(topic, start)) / window

    def close(self) -> None:
        self._running = False
        self._thread.join(timeout=5)
        self.node.destroy_node()
        rt.shutdown()


def started_pid(output: str, label: str) -> int | None:
    """The pid `hand launch` reported for a node (``[launch] <label> started with pid N``)."""
    match = re.search(rf"\[launch\] {re.escape(label)} started with pid (\d+)", output)
    return int(match.group(1)) if match else None
