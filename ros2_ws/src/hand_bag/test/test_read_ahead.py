"""ReadAhead, the player's bag reading thread: order, bounded memory, errors, stopping."""

import threading
import time

import pytest

from bag_helpers import write_bag
from hand_bag.bag_reader import BagReader
from hand_bag.read_ahead import ReadAhead


def test_yields_a_bags_messages_in_order(tmp_path):
    """The read-ahead thread yields the reader's messages, same order."""
    write_bag(tmp_path / "b", n=700)
    direct = [(m.topic, m.log_time, m.data) for m in BagReader(tmp_path / "b").messages()]
    with ReadAhead(BagReader(tmp_path / "b").messages(), batch=64,
                   size=lambda m: len(m.data)) as ahead:
        assert [(m.topic, m.log_time, m.data) for m in ahead] == direct
    assert len(direct) == 1400


def test_reads_at_most_depth_batches_ahead():
    """It reads at most `depth` batches ahead of the consumer."""
    produced = []

    def source():
        for i in range(10_000):
            produced.append(i)
            yield i

    with ReadAhead(source(), batch=10, depth=3) as ahead:
        it = iter(ahead)
        assert next(it) == 0
        time.sleep(0.3)  # let it run as far ahead as it may
        # the batch taken, 3 queued and one being filled (blocked on the full queue)
        assert len(produced) <= 10 * 5, len(produced)
        assert [next(it) for _ in range(100)] == list(range(1, 101))


def test_bytes_bound_what_is_read_ahead():
    """Batches end at a byte budget, so big messages bound memory."""
    produced = []

    def source():  # 1 kB items: a batch of 4 kB is 4 of them
        for i in range(50):
            produced.append(i)
            yield b"x" * 1000

    with ReadAhead(source(), batch=1000, batch_bytes=4000, depth=1, size=len) as ahead:
        it = iter(ahead)
        next(it)
        time.sleep(0.3)
        assert len(produced) <= 3 * 4, len(produced)  # taken, queued, being filled
        assert sum(1 for _ in it) == 49


def test_an_error_in_the_source_comes_after_the_items_before_it():
    """A source's error is raised after the items that preceded it."""
    def source():
        yield 1
        yield 2
        raise RuntimeError("bad chunk")

    got = []
    with ReadAhead(source(), batch=1) as ahead, pytest.raises(RuntimeError, match="bad chunk"):
        for item in ahead:
            got.append(item)
    assert got == [1, 2]


def test_close_stops_an_endless_source_and_runs_its_cleanup():
    """close() stops the thread and runs the source's own cleanup."""
    cleaned = threading.Event()

    def endless():
        try:
            while True:
                yield 0
        finally:
            cleaned.set()

    ahead = ReadAhead(endless(), batch=8, depth=2)
    assert next(iter(ahead)) == 0
    ahead.close()
    assert cleaned.is_set() and not ahead._thread.is_alive()
