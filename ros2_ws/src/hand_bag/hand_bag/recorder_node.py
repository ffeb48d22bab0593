"""The recorder: subscribes raw to the hand's topics from the start and to every topic it
discovers (or a chosen few), and writes the serialised messages, untouched, into a
rosbag2 MCAP bag."""

from __future__ import annotations

import argparse
import collections
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidHandle
from rclpy.node import Node

from hand_bag import qos_profiles, ros_types
from hand_bag.bag_writer import COMPRESSION, BagWriteError, BagWriter, default_bag_name
from hand_bag.hand_topics import KNOWN_TOPICS
from hand_bag.log_timeline import LogTimeline
from hand_bag.node_cli import make_parser, run_with_flags
from hand_bag.selection import TopicSelection
from hand_bag.write_behind import WriteBehind
from hand_runtime import ParameterSpec, declare_parameters

_MB = 1e6
_RECENT = 256  # samples remembered per topic to drop the copy a second reader gets
_BURST = 64  # queued messages taken per callback (other topics get their turn between)


@dataclass
class _Reader:
    profile: dict[str, Any]
    subscription: Any


@dataclass
class _Recorded:
    """A topic being recorded: its readers (more than one when one QoS cannot match
    every publisher) and the QoS its publishers offered."""

    name: str
    type_name: str
    msg_class: Any
    readers: list[_Reader] = field(default_factory=list)
    offered: list[dict[str, Any]] = field(default_factory=list)
    publishers: int = -1  # at the last look, -1: never looked
    in_bag: bool = False
    recent: collections.deque = field(default_factory=lambda: collections.deque(maxlen=_RECENT))
    recent_keys: set = field(default_factory=set)

    def duplicate(self, key: tuple) -> bool:
        """A sample another reader of this topic already delivered."""
        if key in self.recent_keys:
            return True
        if len(self.recent) == self.recent.maxlen:
            self.recent_keys.discard(self.recent[0])
        self.recent.append(key)
        self.recent_keys.add(key)
        return False


def _take_queued(subscription: Any, record: Callable[[bytes, Any], None]) -> None:
    """Take what else waits in the subscription's queue now, up to _BURST messages.

    rclpy's executor takes one message per subscription per wake-up and rebuilds its wait
    set each time: with dozens of subscriptions that caps a recorder at a few thousand
    messages per second. Taking the queued ones here (the executor's own take) keeps up
    with the hand's topics and stamps each one as it is taken."""
    for _ in range(_BURST):
        try:
            with subscription.handle:
                taken = subscription.handle.take_message(subscription.msg_type, True)
        except InvalidHandle:  # destroyed while shutting down
            return
        if taken is None:
            return
        record(*taken)


def _stand_in(profile: dict[str, Any]) -> dict[str, Any]:
    """What a publisher that reached this reader offered, at least, when the graph no
    longer shows it (a one-shot publisher, gone): reliable / latched if the reader is."""
    latched = profile["durability"] == "transient_local"
    return qos_profiles.profile(profile["reliability"], profile["durability"], "keep_last",
                                1 if latched else 10)


class RecorderNode(Node):
    """Record topics to an MCAP bag directory (like ros2 bag record -s mcap). The hand's
    topics are subscribed at start, so one-shot publishers are recorded too; others are
    found by discovery, including ones that appear later. Each is subscribed with QoS
    that matches its publishers, and its bytes are stored as they arrive."""

    PARAMETERS = [
        ParameterSpec("output", "", "bag directory to create (default: "
                      "rosbag2_YYYY_MM_DD-HH_MM_SS)"),
        ParameterSpec("topics", "", "topics to record, separated by commas or spaces "
                      "(empty with no regex: every topic)"),
        ParameterSpec("regex", "", "also record topics matching this regular expression"),
        ParameterSpec("exclude", "", "do not record topics matching this regular "
                      "expression"),
        ParameterSpec("compression", "zstd", "MCAP chunk compression: zstd, lz4 or none"),
        ParameterSpec("chunk_size", 1 << 20, "MCAP chunk size, bytes (uncompressed)"),
        ParameterSpec("max_bag_size", 0, "start a new file beyond this many bytes "
                      "(0: never)"),
        ParameterSpec("max_bag_duration", 0.0, "start a new file after this many seconds "
                      "(0: never)"),
        ParameterSpec("flush_period", 1.0, "seconds between flushes (chunk ended, file "
                      "synced to disk, metadata.yaml rewritten): at most this much is lost "
                      "if the recorder is killed or the power fails"),
        ParameterSpec("discovery_period", 0.5, "seconds between looks for new topics"),
        ParameterSpec("progress_period", 5.0, "seconds between progress lines (0: none)"),
        ParameterSpec("queue_depth", 5000, "subscription history per topic, messages: how "
                      "far the recorder may fall behind (a stall of the process) before a "
                      "message is lost; memory is used only while behind"),
    ]

    def __init__(self, **kwargs: Any) -> None:
        kwargs.setdefault("namespace", "/hand")  # as every hand node: relative names
        super().__init__("hand_bag_recorder", **kwargs)
        self.p = declare_parameters(self, self.PARAMETERS)
        self.exit_code = 0
        self.selection = TopicSelection.from_text(self.p["topics"], self.p["regex"],
                                                  self.p["exclude"])
        for name in ("flush_period", "discovery_period"):
            if not self.p[name] > 0:
                raise ValueError(f"parameter {name} must be > 0")
        if self.p["queue_depth"] < 1:
            raise ValueError("parameter queue_depth must be >= 1")
        bag = BagWriter(self.p["output"] or default_bag_name(),
                        compression=self.p["compression"], chunk_size=self.p["chunk_size"],
                        max_bag_size=self.p["max_bag_size"],
                        max_bag_duration_s=self.p["max_bag_duration"])
        # Compression and disk writes happen in a writer thread: taking messages (and
        # stamping them) never waits for them.
        self.writer = WriteBehind(bag, on_error=self._fail)
        self._topics: dict[str, _Recorded] = {}
        self._skipped: set[str] = set()
        self._failed = False
        self._timeline = LogTimeline()
        self._sim_time = bool(self.get_parameter("use_sim_time").value)
        # The receive clock: the system clock, or with use_sim_time the node's (/clock).
        ros_clock = self.get_clock()
        self._now_ns: Callable[[], int] = (lambda: ros_clock.now().nanoseconds) \
            if self._sim_time else time.time_ns
        # With use_sim_time, what arrives before the first /clock has no time yet: it is
        # held and written at the first /clock time (rosbag2 drops it).
        self._before_clock: collections.deque = collections.deque(maxlen=self.p["queue_depth"])
        self._progress = (time.monotonic(), 0, 0)
        # Timers run on the steady clock: a paused or reset /clock must not stop flushes.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        # Discovery keeps running with only named topics too: a publisher that appears
        # later may offer QoS that none of the topic's readers matches.
        self.create_timer(self.p["discovery_period"], self._discover, clock=steady)
        self.create_timer(self.p["flush_period"], self._flush, clock=steady)
        if self.p["progress_period"] > 0:
            self.create_timer(self.p["progress_period"], self._report_progress, clock=steady)
        self.get_logger().info(f"recording to {self.writer.directory} "
                               f"({self.p['compression']} chunks)")
        self._discover()  # what is there already: subscribed with its publishers' QoS
        self._subscribe_known()

    # -- subscribing ---------------------------------------------------------------------
    def _subscribe_known(self) -> None:
        """The hand's topics, before their publishers are seen (one-shot publishers)."""
        early = []
        for relative, (type_name, latched) in KNOWN_TOPICS.items():
            name = self.resolve_topic_name(relative)
            if name in self._topics or name in self._skipped or not self.selection.wants(name):
                continue
            depth = self.p["queue_depth"]
            reliable = qos_profiles.profile("reliable", "volatile", "keep_last", depth)
            # A latched topic gets a transient-local reader too: the last sample of a
            # latched publisher that came before; the volatile one hears `topic pub`.
            readers = [qos_profiles.profile("reliable", "transient_local", "keep_last", depth),
                       reliable] if latched else [reliable]
            if self._subscribe(name, type_name, [], readers):
                early.append(name)
        if early:
            self.get_logger().info(f"subscribed before any publisher is seen: "
                                   f"{', '.join(early)}")

    def _subscribe(self, name: str, type_name: str, offered: list[dict[str, Any]],
                   readers: list[dict[str, Any]]) -> bool:
        """Readers of `name` with these profiles; the topic enters the bag now if its
        publishers' QoS is known, else at its first message. False if the type is not
        installed here."""
        try:
            msg_class = ros_types.message_class(type_name)
        except ros_types.MessageError as exc:
            self._skipped.add(name)
            self.get_logger().warning(f"not recording {name}: {exc}")
            return False
        topic = _Recorded(name, type_name, msg_class, offered=offered)
        self._topics[name] = topic
        for profile in readers:
            self._add_reader(topic, profile)
        if offered:
            self._add_to_bag(topic)
        return True

    def _add_reader(self, topic: _Recorded, profile: dict[str, Any]) -> None:
        record = self._recorder(topic, profile)
        made: list[Any] = []

        def on_message(data: bytes, info: Any) -> None:
            record(data, info)
            _take_queued(made[0], record)
        subscription = self.create_subscription(topic.msg_class, topic.name, on_message,
                                                ros_types.to_rclpy(profile), raw=True)
        made.append(subscription)
        topic.readers.append(_Reader(profile, subscription))

    def _add_to_bag(self, topic: _Recorded) -> None:
        topic.in_bag = True
        self.writer.add_topic(topic.name, topic.type_name, topic.offered)
        self.get_logger().info(f"recording {topic.name} [{topic.type_name}]")

    # -- discovery -------------------------------------------------------------------------
    def _discover(self) -> None:
        """Subscribe to wanted topics with publishers; for those recorded, keep their
        offered QoS and add a reader when a publisher's QoS matches none of ours."""
        if self._failed:
            return
        for name, types in self.get_topic_names_and_types():
            if name in self._skipped or not self.selection.wants(name):
                continue
            topic = self._topics.get(name)
            if topic is not None:
                count = self.count_publishers(name)
                if count == topic.publishers:
                    continue  # (a cheap look: the publishers' QoS only when they change)
                topic.publishers = count
            publishers = self.get_publishers_info_by_topic(name)
            if not publishers:
                continue  # only subscribers so far: nothing to record yet
            offered = [ros_types.from_rclpy(p.qos_profile) for p in publishers]
            if topic is None:
                want = qos_profiles.subscription_profile(offered, self.p["queue_depth"])
                self._subscribe(name, types[0], offered, [want])
                if name in self._topics:
                    self._topics[name].publishers = len(publishers)
            else:
                self._update_offered(topic, offered)

    def _update_offered(self, topic: _Recorded, offered: list[dict[str, Any]]) -> None:
        topic.offered = offered
        if not topic.in_bag:
            # The bag keeps the QoS known when the topic entered it (as rosbag2): its
            # channels and metadata.yaml must agree (rosbags matches them on it).
            self._add_to_bag(topic)
        unmatched = [w for w in offered
                     if not any(qos_profiles.compatible(r.profile, w) for r in topic.readers)]
        if unmatched:
            want = qos_profiles.subscription_profile(unmatched, self.p["queue_depth"])
            self.get_logger().info(
                f"{topic.name}: a publisher offers {unmatched[0]['reliability']}/"
                f"{unmatched[0]['durability']}; adding a reader that matches it")
            self._add_reader(topic, want)

    # -- messages ----------------------------------------------------------------------------
    def _recorder(self, topic: _Recorded, profile: dict[str, Any]) -> Callable:
        now_ns = self._now_ns

        def on_message(data: bytes, info: Any) -> None:
            # Log time is the receive time, taken here (rosbag2 takes the node's clock in
            # its callback); publish time is the writer's source timestamp.
            now = now_ns()
            if self._failed:
                return
            if len(topic.readers) > 1 and topic.duplicate(
                    (info["source_timestamp"], info["publication_sequence_number"],
                     hash(data))):
                return
            if not topic.in_bag:
                # The first message of a topic not yet seen by discovery (a one-shot
                # publisher): its publishers' QoS, or what this reader proves of it.
                publishers = self.get_publishers_info_by_topic(topic.name)
                topic.offered = [ros_types.from_rclpy(p.qos_profile) for p in publishers] \
                    or [_stand_in(profile)]
                self._add_to_bag(topic)
            if self._sim_time and now == 0:
                if len(self._before_clock) == self._before_clock.maxlen:
                    self.get_logger().warning("no /clock yet: the oldest held message is "
                                              "dropped", throttle_duration_sec=5.0)
                self._before_clock.append((topic.name, data, info["source_timestamp"]))
                return
            while self._before_clock:
                name, held, sent = self._before_clock.popleft()
                self._write(name, held, now, sent)
            self._write(topic.name, data, now, info["source_timestamp"])
        return on_message

    def _write(self, name: str, data: bytes, receive_ns: int, sent_ns: int) -> None:
        stamp = self._timeline.stamp(receive_ns)
        if stamp.shifted_ns:
            self._warn_back_step(stamp.shifted_ns)
        self.writer.write(name, data, stamp.log_ns, sent_ns)

    def _warn_back_step(self, back_ns: int) -> None:
        clock = "/clock" if self._sim_time else "the system clock"
        self.get_logger().warning(
            f"{clock} went back {back_ns / 1e9:.3f} s"
            f"{' (a sim reset?)' if self._sim_time else ''}: log times continue from the "
            f"last one (shifted by {back_ns / 1e9:.3f} s) so that the bag replays in the "
            "order it was received")

    def _fail(self, exc: BagWriteError) -> None:
        # (Called from the writer thread.) The writer names the file and offset; closing
        # keeps what is readable and writes metadata.yaml. Exit code 1 (2 is for bad
        # arguments at start), no traceback.
        self._failed = True
        self.exit_code = 1
        self.get_logger().error(f"{exc}; recording stopped")
        self.context.try_shutdown()

    def _flush(self) -> None:
        if not self._failed:
            self.writer.flush()  # queued behind what was taken before it

    def _report_progress(self) -> None:
        t0, n0, b0 = self._progress
        now, n, b = time.monotonic(), self.writer.message_count, self.writer.bytes_in
        dt = max(now - t0, 1e-9)
        self._progress = (now, n, b)
        self.get_logger().info(
            f"{n} messages ({b / _MB:.1f} MB) on {sum(t.in_bag for t in self._topics.values())}"
            f" topics; {(n - n0) / dt:.0f} msg/s, {(b - b0) / _MB / dt:.1f} MB/s; "
            f"file {self.writer.bytes_written / _MB:.1f} MB")

    def destroy_node(self) -> None:
        # The file first: a launcher escalates a stop (ros2 launch: SIGTERM 5 s after its
        # SIGINT, SIGKILL 5 s after that), so nothing may delay the summary and footer.
        self._close_writer()
        super().destroy_node()

    def _close_writer(self) -> None:
        writer = getattr(self, "writer", None)
        if writer is None or writer.closed:
            return
        try:
            if self._before_clock and not self._failed:
                self._late_line("WARN", f"no /clock came: {len(self._before_clock)} messages "
                                "are written at log time 0")
                while self._before_clock:
                    name, held, sent = self._before_clock.popleft()
                    writer.write(name, held, self._timeline.stamp(0).log_ns, sent)
            writer.close()
            counts = writer.topic_counts()
            self._late_line("INFO", f"bag {writer.directory}: {writer.message_count} messages "
                            f"on {len(counts)} topics, {writer.bytes_written / _MB:.1f} MB in "
                            f"{len(writer.files)} file(s)")
        except OSError as exc:
            self.exit_code = 1
            self._late_line("ERROR", str(exc))

    def _late_line(self, level: str, text: str) -> None:
        """A log line while closing: after a signal the context is already shut down and
        rclpy's logger could not reach /rosout (it says so); then stderr, alike."""
        if not self.context.ok():
            print(f"[{level}] [{time.time():.9f}] [{self.get_logger().name}]: {text}", file=sys.stderr,
                  flush=True)
        elif level == "ERROR":  # one call site per severity, as rclpy's logger requires
            self.get_logger().error(text)
        elif level == "WARN":
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)


EPILOG = """examples:
  recorder_node                                  every topic, into rosbag2_<date>/
  recorder_node -o grasp1 /hand/joint_states /hand/tendon_forces
  recorder_node -o run -e '^/hand/' -x 'tip_wrench' --compression lz4
  recorder_node -o long --max-bag-duration 60 --max-bag-size 1000000000
  recorder_node -o sim --use-sim-time            log time from /clock
Stop with Ctrl-C: the last file gets its summary and metadata.yaml its counts. If the
recorder is killed or the power fails, everything up to the last flush (at most
flush_period ago) is on disk and readable; `hand bag reindex` makes the file whole.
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
                        help="seconds between flushes to disk (default 1)")
    parser.add_argument("--discovery-period", type=float,
                        help="seconds between looks for new topics (default 0.5)")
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
              "flush_period": ns.flush_period, "discovery_period": ns.discovery_period,
              "progress_period": ns.progress_period, "queue_depth": ns.queue_depth,
              "topics": ",".join(ns.topics) if ns.topics else None}
    extra = ["-p", "use_sim_time:=true"] if ns.use_sim_time else []
    return {k: v for k, v in values.items() if v is not None}, extra


def main(argv: Sequence[str] | None = None, prog: str = "recorder_node") -> int:
    return run_with_flags(RecorderNode, build_parser(prog), _parameters, argv,
                          executable=prog)


if __name__ == "__main__":
    raise SystemExit(main())
