"""A single-threaded executor: one WaitSet over every reader, timers by deadline."""

from __future__ import annotations

import time
from typing import Any

from cyclonedds.core import WaitSet

from hand_runtime.dds.context import Context, default_context

_MAX_WAIT_NS = 100_000_000  # bounded waits let SIGINT through promptly


class SingleThreadedExecutor:
    def __init__(self, *, context: Context | None = None) -> None:
        self.context = context or default_context
        self._nodes: list[Any] = []
        self._waitset: WaitSet | None = None
        self._attached: list[Any] = []
        self._version: tuple = ()
        self._entities: list[Any] = []
        self._timers: list[Any] = []

    def add_node(self, node: Any) -> bool:
        if node not in self._nodes:
            self._nodes.append(node)
        return True

    def remove_node(self, node: Any) -> None:
        if node in self._nodes:
            self._nodes.remove(node)

    def get_nodes(self) -> list[Any]:
        return list(self._nodes)

    def _sync(self) -> None:
        """Refresh the cached entity and timer lists when any node's set of them changed."""
        version = tuple((id(n), n.entities_version) for n in self._nodes)
        if version == self._version:
            return
        self._version = version
        if self._waitset is None:
            self._waitset = WaitSet(self.context.participant)
            self._waitset.attach(self.context.guard)
        self._entities = [e for n in self._nodes
                          for e in (*n.subscriptions, *n.services, *n.clients)]
        self._timers = [t for n in self._nodes for t in n.timers]
        for entity in self._entities:
            condition = entity._reader.condition
            if condition not in self._attached:
                self._waitset.attach(condition)
                self._attached.append(condition)  # keeps it alive while attached

    def spin_once(self, timeout_sec: float | None = None) -> None:
        """Wait up to timeout_sec for work, then do all that is ready."""
        if not self.context.ok():
            return
        self._sync()
        wait_ns = _MAX_WAIT_NS if timeout_sec is None else int(max(timeout_sec, 0) * 1e9)
        for timer in self._timers:
            due = timer.time_until_call_ns()
            if due is not None and due < wait_ns:
                wait_ns = due
        if wait_ns > 0:
            self._waitset.wait(min(wait_ns, _MAX_WAIT_NS))
            self.context.guard.set(False)
        for entity in self._entities:
            if self.context.ok():
                entity.dispatch()
        for timer in self._timers:
            if self.context.ok():
                timer.call_if_due()

    def spin(self) -> None:
        while self.context.ok() and self._nodes:
            self.spin_once()

    def spin_until_future_complete(self, future: Any, timeout_sec: float | None = None) -> None:
        deadline = None if timeout_sec is None else time.monotonic() + timeout_sec
        while self.context.ok() and not future.done():
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                return
            self.spin_once(0.05 if left is None else min(left, 0.05))

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        self._nodes.clear()
        return True


def _executor_for(node: Any, executor: SingleThreadedExecutor | None) -> SingleThreadedExecutor:
    if executor is None:
        # One executor (and WaitSet) per node across spin_once calls, not one per call.
        executor = getattr(node, "_default_executor", None)
        if executor is None:
            executor = node._default_executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    return executor


def spin(node: Any, executor: SingleThreadedExecutor | None = None) -> None:
    _executor_for(node, executor).spin()


def spin_once(node: Any, *, executor: SingleThreadedExecutor | None = None,
              timeout_sec: float | None = None) -> None:
    _executor_for(node, executor).spin_once(timeout_sec)


def spin_until_future_complete(node: Any, future: Any,
                               executor: SingleThreadedExecutor | None = None,
                               timeout_sec: float | None = None) -> None:
    _executor_for(node, executor).spin_until_future_complete(future, timeout_sec)
