"""Read ahead of playback: a bag's messages decoded in a thread of their own. No middleware.

Reading a bag is bursty: each MCAP chunk is decompressed and split into its records at
once (tens of milliseconds for a 1 MiB chunk of small messages). Done in the thread that
publishes, that burst would land on the schedule; done here, a few batches ahead, the
publishing thread only takes finished messages off a queue.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable, Iterable, Iterator
from typing import Any, Generic, TypeVar

T = TypeVar("T")

_END = object()


class _Failure:
    def __init__(self, exc: BaseException) -> None:
        self.exc = exc


class ReadAhead(Generic[T]):
    """Iterate `source` in a background thread, at most `depth` batches ahead.

    A batch ends after `batch` items or `batch_bytes` bytes (`size` of each item), which
    bounds the memory held ahead. Items come out in order; an exception raised by `source`
    is raised by the iteration here, after the items before it. `close()` stops the thread.
    """

    def __init__(self, source: Iterable[T], *, batch: int = 256, batch_bytes: int = 8 << 20,
                 depth: int = 4, size: Callable[[T], int] = lambda _item: 0) -> None:
        if batch < 1 or depth < 1:
            raise ValueError("batch and depth must be >= 1")
        self._batch, self._batch_bytes, self._size = batch, batch_bytes, size
        self._queue: queue.Queue[Any] = queue.Queue(maxsize=depth)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._fill, args=(iter(source),),
                                        name="bag-read-ahead", daemon=True)
        self._thread.start()

    def _fill(self, items: Iterator[T]) -> None:
        try:
            batch: list[T] = []
            nbytes = 0
            for item in items:
                batch.append(item)
                nbytes += self._size(item)
                if len(batch) >= self._batch or nbytes >= self._batch_bytes:
                    if not self._put(batch):
                        return
                    batch, nbytes = [], 0
            if batch and not self._put(batch):
                return
            self._put(_END)
        except BaseException as exc:  # noqa: BLE001 - handed to the consumer, raised there
            self._put(_Failure(exc))
        finally:
            close = getattr(items, "close", None)
            if close is not None:
                close()  # a generator's own cleanup (open files) runs here, in its thread

    def _put(self, item: Any) -> bool:
        while not self._stop.is_set():
            try:
                self._queue.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def __iter__(self) -> Iterator[T]:
        while True:
            item = self._queue.get()
            if item is _END:
                return
            if isinstance(item, _Failure):
                raise item.exc
            yield from item

    def close(self) -> None:
        """Stop reading ahead (what was not taken is dropped) and wait for the thread."""
        self._stop.set()
        while self._thread.is_alive():
            try:
                self._queue.get(timeout=0.05)  # unblock a put waiting on a full queue
            except queue.Empty:
                pass
        self._thread.join()

    def __enter__(self) -> "ReadAhead[T]":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
