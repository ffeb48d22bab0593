"""A BagWriter driven from a thread of its own. Plain Python, no middleware.

Compressing a 1 MiB chunk (zstd) and writing it takes milliseconds, tens of them for
camera images on a busy machine; done in the thread that takes messages from DDS, that
time is lost to taking them, the subscription queues fill and log times (taken when a
message is taken) fall behind. Here the taking thread only queues each message; a writer
thread writes them in order, as rosbag2's recorder does with its cache. The queue is
bounded in bytes: past the bound the taker waits (the DDS queues hold what arrives
meanwhile), so memory stays bounded and a slow disk slows the recording, not the machine.
"""

from __future__ import annotations

import collections
import errno
import threading
from typing import Any, Callable

from hand_bag.bag_writer import BagWriteError, BagWriter

_STOP = object()


class WriteBehind:
    """Queue writes for `writer` and perform them in a writer thread, in order. The first
    BagWriteError is passed to `on_error` (from the writer thread) and ends the writing:
    what is queued after it is dropped. `close()` writes what is queued, then closes."""

    def __init__(self, writer: BagWriter, on_error: Callable[[BagWriteError], None],
                 max_bytes: int = 64 << 20) -> None:
        self.writer = writer
        self.max_bytes = int(max_bytes)
        self.error: BagWriteError | None = None
        self._on_error = on_error
        self._queue: collections.deque = collections.deque()
        self._bytes = 0
        self._cond = threading.Condition()
        self._thread = threading.Thread(target=self._run, name="bag-writer", daemon=True)
        self._thread.start()

    # -- the taking side ----------------------------------------------------------------
    def add_topic(self, *args: Any, **kwargs: Any) -> None:
        self._put(self.writer.add_topic, args, kwargs, 0)

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        self._put(self.writer.write, (topic, data, log_time_ns, publish_time_ns), None,
                  len(data))

    def flush(self) -> None:
        self._put(self.writer.flush, (), None, 0)

    def _put(self, fn: Callable, args: tuple, kwargs: dict | None, size: int) -> None:
        with self._cond:
            while self._bytes > self.max_bytes and self.error is None:
                self._cond.wait()  # back-pressure: the writer is behind by max_bytes
            if self.error is not None:
                return
            self._queue.append((fn, args, kwargs, size))
            self._bytes += size
            if len(self._queue) == 1:
                self._cond.notify_all()  # the writer waits only on an empty queue

    def close(self) -> None:
        """Write everything queued, stop the thread, close the bag (summary, metadata)."""
        if self._thread.is_alive():
            with self._cond:
                self._queue.append((_STOP, (), None, 0))
                self._cond.notify_all()
            self._thread.join()
        self.writer.close()

    # -- the writer thread ------------------------------------------------------------------
    def _run(self) -> None:
        while True:
            with self._cond:
                while not self._queue:
                    self._cond.wait()
                batch = list(self._queue)
                self._queue.clear()
            done = 0
            for fn, args, kwargs, size in batch:
                if fn is _STOP:
                    return
                if self.error is None:
                    try:
                        fn(*args, **(kwargs or {}))
                    except BagWriteError as exc:
                        self._stop_writing(exc)
                    except Exception as exc:  # noqa: BLE001 - a bug: stop, say so, never hang
                        self._stop_writing(BagWriteError(errno.EIO, f"the bag writer failed: "
                                                         f"{exc!r}"))
                done += size
            with self._cond:
                self._bytes -= done
                self._cond.notify_all()

    def _stop_writing(self, exc: BagWriteError) -> None:
        with self._cond:
            self.error = exc
            self._cond.notify_all()  # a taker waiting on back-pressure gives up
        self._on_error(exc)

    # -- what was written (read from the taking side: approximate while running) --------
    def __getattr__(self, name: str) -> Any:
        return getattr(self.writer, name)
