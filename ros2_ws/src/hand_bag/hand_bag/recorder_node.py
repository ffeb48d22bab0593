"""The recorder: subscribes to every topic it discovers (or a chosen few) and writes the
serialised messages, untouched, into a rosbag2 MCAP bag."""

from __future__ import annotations

import argparse
import gc
import queue
import signal
import sys
import threading
import time
from typing import Any, Sequence

import hand_runtime as rt
from hand_bag import qos_profiles
from hand_bag.bag_writer import COMPRESSION, BagWriteError, BagWriter, default_bag_name
from hand_bag.node_cli import make_parser, run_with_flags
from hand_bag.playback_clock import BACK_STEP_NS
from hand_bag.selection import TopicSelection
from hand_runtime import messages

_MB = 1e6


class RecorderNode(rt.Node):
    """Record topics to an MCAP bag directory (like ros2 bag record -s mcap). Topics are
    found by discovery, including ones that appear after the start; each is subscribed
    with QoS that matches its publishers, and its bytes are stored as they arrive."""

    PARAMETERS = [
        rt.ParameterSpec("output", "", "bag directory to create (default: "
                         "rosbag2_YYYY_MM_DD-HH_MM_SS)"),
        rt.ParameterSpec("topics", "", "topics to record, separated by commas or spaces "
                         "(empty with no regex: every topic)"),
        rt.ParameterSpec("regex", "", "also record topics matching this regular expression"),
        rt.ParameterSpec("exclude", "", "do not record topics matching this regular "
                         "expression"),
        rt.ParameterSpec("compression", "zstd", "MCAP chunk compression: zstd, lz4 or none"),
        rt.ParameterSpec("chunk_size", 1 << 20, "MCAP chunk size, bytes (uncompressed)"),
        rt.ParameterSpec("max_bag_size", 0, "start a new file beyond this many bytes "
                         "(0: never)"),
        rt.ParameterSpec("max_bag_duration", 0.0, "start a new file after this many seconds "
                         "(0: never)"),
        rt.ParameterSpec("flush_period", 1.0, "seconds between forced chunk ends: at most "
                         "this much is lost if the recorder is killed"),
        rt.ParameterSpec("discovery_period", 0.5, "seconds between looks for new topics"),
        rt.ParameterSpec("progress_period", 5.0, "seconds between progress lines (0: none)"),
        rt.ParameterSpec("queue_depth", 5000, "subscription history per topic, messages: how "
                         "far the recorder may fall behind (a stall of the process) before a "
                         "message is lost; memory is used only while behind"),
    ]

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("hand_bag_recorder", **kwargs)
        self.p = rt.declare_parameters(self, self.PARAMETERS)
        self.exit_code = 0
        self.selection = TopicSelection.from_text(self.p["topics"], self.p["regex"],
                                                  self.p["exclude"])
        if self.p["queue_depth"] < 1:
            raise ValueError("parameter queue_depth must be >= 1")
        self.writer = BagWriter(self.p["output"] or default_bag_name(),
                                compression=self.p["compression"],
                                chunk_size=self.p["chunk_size"],
                                max_bag_size=self.p["max_bag_size"],
                                max_bag_duration_s=self.p["max_bag_duration"])
        self._recorded: dict[str, Any] = {}
        self._sim_time = bool(self.get_parameter("use_sim_time").value)
        self._last_sim_ns = 0
        self._skipped: set[str] = set()
        # Graph queries cost milliseconds of Python each (one per topic, too): a discovery
        # thread makes them, like rosbag2's, and the executor only subscribes to what it
        # found, so they never delay taking messages (which stamps their receive time).
        self._found: queue.SimpleQueue = queue.SimpleQueue()
        self._discovery_stop = threading.Event()
        self._discovery = threading.Thread(target=self._discovery_loop, name="bag-discovery",
                                           daemon=True)
        self._progress = (time.monotonic(), 0, 0)
        self._in_write = False
        self._stop_requested = False
        self._defer_stop_signals()
        # Every callback is guarded: a stop signal never lands inside Cyclone's callbacks
        # (which would turn it into another error) or inside a write.
        self.create_timer(self.p["discovery_period"], self._guarded(self._subscribe_found))
        self.create_timer(self.p["flush_period"], self._guarded(self.writer.flush))
        if self.p["progress_period"] > 0:
            self.create_timer(self.p["progress_period"], self._guarded(self._report_progress))
        self.get_logger().info(f"recording to {self.writer.directory} "
                               f"({self.p['compression']} chunks)")
        for found in self._discover():  # what is there already is recorded from the start
            self._guarded(self._subscribe)(*found)
        # The discovery thread must get the GIL back to the executor at once (default
        # hand-off interval: 5 ms); start-up objects stay out of the collector's full passes.
        sys.setswitchinterval(0.0005)
        gc.collect()
        gc.freeze()
        if not self._all_named_recorded():
            self._discovery.start()

    def _discover(self) -> list[tuple[str, str, list[Any]]]:
        """(name, type, publishers) of each wanted topic with publishers not yet recorded."""
        found = []
        for name, types in self.get_topic_names_and_types():
            if name in self._recorded or name in self._skipped:
                continue
            if not self.selection.wants(name):
                continue
            publishers = self.get_publishers_info_by_topic(name)
            if not publishers:
                continue  # only subscribers so far: nothing to record yet
            found.append((name, types[0], publishers))
        return found

    def _all_named_recorded(self) -> bool:
        """Only named topics are wanted and each is recorded (or skipped): nothing more
        to discover, as rosbag2 stops discovery then."""
        sel = self.selection
        if sel.everything or sel.regex is not None:
            return False
        return all(t in self._recorded or t in self._skipped
                   for t in sel.topics if sel.wants(t))

    def _discovery_loop(self) -> None:
        failures = 0
        while not self._discovery_stop.wait(self.p["discovery_period"]):
            try:
                for found in self._discover():
                    self._found.put(found)
                failures = 0
            except Exception as exc:  # noqa: BLE001 - a graph query failed: try again later
                failures += 1
                if failures == 1:
                    self.get_logger().warn(f"topic discovery failed: {exc}")
            if self._all_named_recorded():
                return

    def _subscribe_found(self) -> None:
        while True:
            try:
                name, type_name, publishers = self._found.get_nowait()
            except queue.Empty:
                return
            if name not in self._recorded and name not in self._skipped:
                self._subscribe(name, type_name, publishers)
                if self._all_named_recorded():
                    self._discovery_stop.set()

    def _subscribe(self, name: str, type_name: str, publishers: list[Any]) -> None:
        try:
            msg_class = rt.msg_type(type_name)
            type_hash = messages.type_hash(type_name)
        except (messages.MessageError, ValueError, KeyError) as exc:
            self._skipped.add(name)
            self.get_logger().warn(f"not recording {name}: type {type_name} is unknown "
                                   f"here ({exc})")
            return
        offered = [_profile_dict(p.qos_profile) for p in publishers]
        self.writer.add_topic(name, type_name, offered, type_hash=type_hash)
        want = qos_profiles.subscription_profile(offered, self.p["queue_depth"])
        self._recorded[name] = self.create_subscription(
            msg_class, name, self._recorder_for(name), _rt_profile(want), raw=True)
        self.get_logger().info(f"recording {name} [{type_name}]")

    def _recorder_for(self, topic: str) -> Any:
        write = self._guarded(self.writer.write)

        def on_message(data: bytes, info: Any) -> None:
            # Receive time is the log time and the writer's stamp the publish time, as
            # rosbag2 stores them.
            write(topic, data, self._receive_time(info), info["source_timestamp"])
        return on_message

    def _receive_time(self, info: Any) -> int:
        """The wall receive time; with use_sim_time the node's clock (/clock), as
        ros2 bag record --use-sim-time stamps it, warning when it goes back (a reset)."""
        if not self._sim_time:
            return info["received_timestamp"]
        now = self.get_clock().now().nanoseconds
        if now < self._last_sim_ns - BACK_STEP_NS:
            self.get_logger().warning(
                f"/clock went back {1e-9 * (self._last_sim_ns - now):.3f} s (a sim reset?): "
                "this bag's log times go back too and a player cannot replay both runs in "
                "time; record with use_sim_time false to keep them apart on wall time")
        self._last_sim_ns = now
        return now

    def _guarded(self, fn: Any) -> Any:
        """`fn` made uninterruptible by Ctrl-C / SIGTERM: a stop that arrives during it
        takes effect right after it, so the file is never left half-updated. A write that
        fails (disk full, ...) stops the recording cleanly with one clear error line."""
        def call(*args: Any) -> Any:
            self._in_write = True
            try:
                return fn(*args)
            except BagWriteError as exc:
                # The writer names the file and offset; closing keeps what is readable
                # and writes metadata.yaml. Exit code 1: it failed while running (2 is
                # for bad arguments at start), without a traceback: nothing is broken.
                self.get_logger().error(f"{exc}; recording stopped")
                self.exit_code = 1
                raise KeyboardInterrupt from None
            finally:
                self._in_write = False
                if self._stop_requested:
                    raise KeyboardInterrupt
        return call

    def _defer_stop_signals(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        stopping: list[int] = []

        def handler(signum: int, frame: Any) -> None:
            if stopping:
                return  # the first signal started a clean stop; let it finish
            stopping.append(signum)
            self._stop_requested = True  # also ends the next write, should this raise be lost
            if not self._in_write:
                raise KeyboardInterrupt

        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, handler)

    def _report_progress(self) -> None:
        t0, n0, b0 = self._progress
        now, n, b = time.monotonic(), self.writer.message_count, self.writer.bytes_in
        dt = max(now - t0, 1e-9)
        self._progress = (now, n, b)
        self.get_logger().info(
            f"{n} messages ({b / _MB:.1f} MB) on {len(self._recorded)} topics; "
            f"{(n - n0) / dt:.0f} msg/s, {(b - b0) / _MB / dt:.1f} MB/s; "
            f"file {self.writer.bytes_written / _MB:.1f} MB")

    def destroy_node(self) -> None:
        # The file first: a launcher escalates a stop (ros2 launch: SIGTERM 5 s after its
        # SIGINT, SIGKILL 5 s after that), so nothing may delay the summary and footer,
        # least of all a discovery thread in a slow graph query (it never touches the
        # writer: it only queues what it found).
        discovery = getattr(self, "_discovery", None)
        if discovery is not None:
            self._discovery_stop.set()
        self._close_writer()
        if discovery is not None and discovery.is_alive():
            discovery.join(timeout=5)  # before DDS shuts down under its graph queries
        super().destroy_node()

    def _close_writer(self) -> None:
        writer = getattr(self, "writer", None)
        if writer is not None and not writer.closed:
            try:
                writer.close()
                counts = writer.topic_counts()
                self.get_logger().info(
                    f"bag {writer.directory}: {writer.message_count} messages on "
                    f"{len(counts)} topics, {writer.bytes_written / _MB:.1f} MB in "
                    f"{len(writer.files)} file(s)")
            except OSError as exc:
                self.exit_code = 1
                self.get_logger().error(str(exc))


def _profile_dict(profile: Any) -> dict[str, Any]:
    """rclpy / hand_runtime QoSProfile -> the plain dict the bag stores."""
    def name(policy: Any) -> str:
        return getattr(policy, "name", str(policy)).lower()
    return qos_profiles.profile(name(profile.reliability), name(profile.durability),
                                name(profile.history), int(profile.depth))


def _rt_profile(p: dict[str, Any]) -> Any:
    return rt.QoSProfile(
        depth=p["depth"],
        reliability=(rt.ReliabilityPolicy.BEST_EFFORT if p["reliability"] == "best_effort"
                     else rt.ReliabilityPolicy.RELIABLE),
        durability=(rt.DurabilityPolicy.TRANSIENT_LOCAL if p["durability"] == "transient_local"
                    else rt.DurabilityPolicy.VOLATILE),
        history=rt.HistoryPolicy.KEEP_LAST)


EPILOG = """examples:
  recorder_node                                  every topic, into rosbag2_<date>/
  recorder_node -o grasp1 /hand/joint_states /hand/tendon_forces
  recorder_node -o run -e '^/hand/' -x 'tip_wrench' --compression lz4
  recorder_node -o long --max-bag-duration 60 --max-bag-size 1000000000
Stop with Ctrl-C: the last file gets its summary and metadata.yaml its counts. If the
recorder is killed, every chunk finished before (at most flush_period ago) is readable.
"""


def build_parser(prog: str = "recorder_node") -> argparse.ArgumentParser:
    parser = make_parser(prog, RecorderNode.__doc__ or "", EPILOG)
    parser.add_argument("topics", nargs="*", help="topics to record (default: all)")
    parser.add_argument("-a", "--all", action="store_true",
                        help="record every topic (the default when none is named)")
    parser.add_argument("-o", "--output", help="bag directory to create")
    parser.add_argument("-e", "--regex", help="record topics matching this regex")
    parser.add_argument("-x", "--exclude", help="skip topics matching this regex")
    parser.add_argument("--compression", choices=sorted(COMPRESSION),
                        help="chunk compression (default zstd)")
    parser.add_argument("--chunk-size", type=int, help="chunk size in bytes (default 1 MiB)")
    parser.add_argument("-b", "--max-bag-size", type=int, help="split beyond this many bytes")
    parser.add_argument("-d", "--max-bag-duration", type=float,
                        help="split after this many seconds")
    parser.add_argument("--flush-period", type=float,
                        help="seconds between forced chunk ends (default 1)")
    parser.add_argument("--progress-period", type=float,
                        help="seconds between progress lines (default 5, 0: none)")
    parser.add_argument("--queue-depth", type=int, help="per-topic subscription depth")
    parser.add_argument("--use-sim-time", action="store_true",
                        help="log time from /clock (sim time), not the receive wall time")
    return parser


def _parameters(ns: argparse.Namespace) -> tuple[dict, list[str]]:
    if ns.all and (ns.topics or ns.regex):
        raise SystemExit("recorder: error: --all records everything; do not also name "
                         "topics or a regex")
    values = {"output": ns.output, "regex": ns.regex, "exclude": ns.exclude,
              "compression": ns.compression, "chunk_size": ns.chunk_size,
              "max_bag_size": ns.max_bag_size, "max_bag_duration": ns.max_bag_duration,
              "flush_period": ns.flush_period, "progress_period": ns.progress_period,
              "queue_depth": ns.queue_depth,
              "topics": ",".join(ns.topics) if ns.topics else None}
    extra = ["-p", "use_sim_time:=true"] if ns.use_sim_time else []
    return {k: v for k, v in values.items() if v is not None}, extra


def main(argv: Sequence[str] | None = None, prog: str = "recorder_node") -> int:
    return run_with_flags(RecorderNode, build_parser(prog), _parameters, argv,
                          executable=prog)


if __name__ == "__main__":
    raise SystemExit(main())
