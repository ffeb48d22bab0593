"""The short-lived node behind `hand topic` and `hand service`."""

from __future__ import annotations

import os
import time
from contextlib import contextmanager
from typing import Any, Iterator

import hand_runtime as rt


@contextmanager
def cli_node(kind: str) -> Iterator[Any]:
    """Join the DDS domain as `hand_<kind>_<pid>` (like ros2cli's _ros2cli_ nodes)."""
    rt.init(args=[])
    node = rt.Node(f"_hand_{kind}_{os.getpid()}", start_parameter_services=False,
                   enable_rosout=False)
    try:
        yield node
    finally:
        node.destroy_node()
        rt.try_shutdown()


def wait_for_type(node: Any, name: str, timeout: float, services: bool = False) -> str | None:
    """The type of topic (or service) `name` once discovery has seen it, else None."""
    deadline = time.monotonic() + timeout
    while True:
        found = node.get_service_names_and_types() if services else \
            node.get_topic_names_and_types()
        for topic, types in found:
            if topic == name and types:
                return types[0]
        if time.monotonic() >= deadline:
            return None
        time.sleep(0.05)


def wait_for_server(node: Any, client: Any, timeout: float) -> bool:
    """Wait for the service, then spin a moment: the client sees the server first, and a
    server on rmw_cyclonedds drops the reply if it has not yet seen our reply reader
    after 100 ms (likely on a loaded machine). Both backends."""
    if not client.wait_for_service(timeout_sec=timeout):
        return False
    end = time.monotonic() + 0.3
    while time.monotonic() < end:
        rt.spin_once(node, timeout_sec=0.05)
    return True


def usage_error(message: str) -> Exception:
    from hand_bringup.cli import UsageError

    return UsageError(message)


def list_names(kind: str, spin_time: float, show_types: bool) -> int:
    """`hand topic list` / `hand service list`: what discovery saw after spin_time."""
    with cli_node(kind) as node:
        time.sleep(spin_time)
        found = node.get_service_names_and_types() if kind == "service" else \
            node.get_topic_names_and_types()
        for name, types in found:
            print(f"{name} [{', '.join(types)}]" if show_types else name)
    return 0
