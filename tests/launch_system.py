"""Shared pieces of the launch system tests: a probe node that timestamps what arrives."""

from __future__ import annotations

import os
import re
import sys
import threading
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from hand_runtime.type_names import msg_type

ROOT = Path(__file__).resolve().parents[1]

HAND = os.path.join(os.path.dirname(sys.executable), "hand")  # the console script


class Probe:
    """A node in the test process that subscribes to topics and keeps each message's
    arrival time (monotonic), spun in a thread of its own so arrivals are stamped when
    they come, not when a test looks. It also keeps the writer's source timestamp (wall
    time, s): the moment a node published, which a late arrival at the probe (a loaded
    probe, a reliable retransmission) does not move."""

    def __init__(self, name: str) -> None:
        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.arrivals: dict[str, list[tuple[float, float, Any]]] = defaultdict(list)
        self.subscriptions: dict[str, Any] = {}
        self._lock = threading.Lock()
        self._running = True
        self._thread = threading.Thread(target=self._spin, daemon=True)

    def watch(self, topic: str, type_name: str, keep: bool = False) -> None:
        # Volatile and reliable: matches volatile and transient-local writers alike.
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)

        def on_message(msg: Any, info: Any) -> None:
            arrived, source = time.monotonic(), info["source_timestamp"] * 1e-9
            with self._lock:
                self.arrivals[topic].append((arrived, source, msg if keep else None))

        self.subscriptions[topic] = self.node.create_subscription(msg_type(type_name), topic,
                                                                 on_message, qos)

    def publishers_matched(self, topic: str) -> int:
        """How many writers the subscription on `topic` is matched with now."""
        return self.subscriptions[topic].get_publisher_count()

    def trigger(self, service: str, timeout: float = 20.0) -> Any:
        """Call a std_srvs/Trigger service (answered through the probe's own spin thread)."""
        from std_srvs.srv import Trigger
        client = self.node.create_client(Trigger, service)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise TimeoutError(f"no service {service} within {timeout} s")
            future = client.call_async(Trigger.Request())
            deadline = time.monotonic() + timeout
            while not future.done() and time.monotonic() < deadline:
                time.sleep(0.01)
            if not future.done():
                raise TimeoutError(f"{service} did not answer within {timeout} s")
            return future.result()
        finally:
            self.node.destroy_client(client)

    def start(self) -> "Probe":
        self._thread.start()
        return self

    def _spin(self) -> None:
        while self._running and self.context.ok():
            self.executor.spin_once(timeout_sec=0.01)

    def times(self, topic: str, since: float = 0.0) -> list[float]:
        with self._lock:
            return [t for t, _, _ in self.arrivals[topic] if t >= since]

    def sources(self, topic: str, since: float = 0.0) -> list[float]:
        """Writers' source timestamps (wall time, s) of what arrived since `since`."""
        with self._lock:
            return [s for t, s, _ in self.arrivals[topic] if t >= since]

    def messages(self, topic: str, since: float = 0.0) -> list[Any]:
        with self._lock:
            return [m for t, _, m in self.arrivals[topic] if t >= since]

    def rate(self, topic: str, window: float) -> float:
        """Messages per second over the last ``window`` seconds (waits that long)."""
        start = time.monotonic()
        time.sleep(window)
        return len(self.times(topic, start)) / window

    def close(self) -> None:
        self._running = False
        self._thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def started_pid(output: str, label: str) -> int | None:
    """The pid `hand launch` reported for a node (``[launch] <label> started with pid N``)."""
    match = re.search(rf"\[launch\] {re.escape(label)} started with pid (\d+)", output)
    return int(match.group(1)) if match else None


def demonstrator_subject(path: Path) -> Path:
    """The demonstrator's subject skeleton, calibrated from its true marker points (flat,
    then the calibration motion), written to ``path`` (as hand_skill_capture's own node
    test builds it): with it, and the demonstrator's calibration_s:=0.0, a test starts
    with the grasp instead of the demonstrator's calibration phase."""
    sys.path.insert(0, str(ROOT / "ros2_ws/src/hand_skill_capture/test"))
    import demonstrator_capture as dc
    import numpy as np

    from hand_skill_capture import skeleton as sk
    with dc.Demonstrator("open_close") as demo:
        truth = np.array([dc.render_pose(demo, q)[2] for q in dc.calibration_sequence()])
    sk.calibrate(truth[:6], truth[6:]).to_yaml(path)
    return path
