"""The player: publishes a bag's messages onto their topics with the recorded timing."""

from __future__ import annotations

import argparse
import gc
import itertools
import os
import sys
import threading
import time
from typing import Any, Sequence

from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from hand_bag import qos_profiles, ros_types
from hand_bag.bag_reader import BagReader, BagTopic
from hand_bag.node_cli import make_parser, run_with_flags
from hand_bag.playback_clock import PlaybackClock
from hand_bag.read_ahead import ReadAhead
from hand_bag.selection import TopicSelection
from hand_runtime import ParameterSpec, declare_parameters

_DRAIN_S = 0.5  # after the last message, time for reliable readers to receive it
# The last stretch before a deadline is busy-waited (yielding the CPU): a sleep wakes up
# some 0.1 ms late even on an idle machine (timer slack), later on a busy one.
_SPIN_NS = 300_000


class PlayerNode(Node):
    """Play an MCAP bag (a rosbag2 directory or an .mcap file) onto its topics (like
    ros2 bag play): recorded timing scaled by rate, QoS as recorded, optional /clock,
    pause and resume through the ~/pause, ~/resume and ~/toggle_paused services. Each
    topic whose type is installed plays (service event topics too); a topic of another
    type, or not CDR, is skipped with a warning."""

    PARAMETERS = [
        ParameterSpec("bag", "", "bag directory or .mcap file to play"),
        ParameterSpec("rate", 1.0, "playback speed factor (0: as fast as possible)"),
        ParameterSpec("loop", False, "start again at the end"),
        ParameterSpec("start_offset", 0.0, "seconds into the bag to start at"),
        ParameterSpec("topics", "", "topics to play, separated by commas or spaces "
                      "(empty with no regex: all)"),
        ParameterSpec("regex", "", "also play topics matching this regular expression"),
        ParameterSpec("exclude", "", "do not play topics matching this regular expression"),
        ParameterSpec("clock", 0.0, "publish /clock from bag time at this rate, Hz "
                      "(0: off)"),
        ParameterSpec("delay", 0.0, "seconds to wait after creating the publishers"),
        ParameterSpec("wait_for_subscribers", 0.0, "wait up to this many seconds until "
                      "every topic has a subscriber"),
        ParameterSpec("start_paused", False, "start paused (resume with ~/resume)"),
    ]

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("hand_bag_player", **kwargs)
        self.p = declare_parameters(self, self.PARAMETERS)
        self.exit_code = 0
        if not self.p["bag"]:
            raise ValueError("no bag given (player_node BAG, or -p bag:=BAG)")
        if self.p["start_offset"] < 0 or self.p["clock"] < 0 or self.p["delay"] < 0:
            raise ValueError("start_offset, clock and delay must be >= 0")
        self.playback = PlaybackClock(self.p["rate"])
        # Paused from the start, not from the first message: a ~/resume that comes while
        # the player still waits for subscribers must not be lost.
        self.playback.start(0, paused=self.p["start_paused"])
        self.reader = BagReader(self.p["bag"])
        self.reader.scan_topics()
        selection = TopicSelection.from_text(self.p["topics"], self.p["regex"],
                                             self.p["exclude"])
        wanted = [t for t in self.reader.topics.values() if selection.wants(t.name)]
        if self.p["clock"] and any(t.name == "/clock" for t in wanted):
            # Two clocks would make every use_sim_time node jump between timelines; as
            # ros2 bag play --clock does (rosbag2 PR 1646), the player's clock wins.
            self.get_logger().info("not playing the recorded /clock: --clock publishes "
                                   "/clock from bag time instead")
            wanted = [t for t in wanted if t.name != "/clock"]
        self._bag_publishers = {t.name: self._publisher(t) for t in wanted}
        self._bag_publishers = {k: v for k, v in self._bag_publishers.items() if v is not None}
        # Playback's origin is the bag's first message as the time-ordered reader gives it,
        # not a summary's start time (which a writer may put after that message).
        self._origin = self.reader.first_log_time()
        self._clock_pub = self.create_publisher(Clock, "/clock", QoSProfile(depth=10)) \
            if self.p["clock"] else None
        for name, action in (("pause", self.playback.pause), ("resume", self.playback.resume),
                             ("toggle_paused", self.playback.toggle)):
            self.create_service(Trigger, f"~/{name}", self._service(name, action))
        self.played = 0
        # The play thread must get the GIL back promptly when a deadline comes (default
        # hand-off interval: 5 ms, the size of the timing budget).
        sys.setswitchinterval(0.0005)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="bag-player", daemon=True)
        self._thread.start()

    def _publisher(self, topic: BagTopic) -> Any:
        """A publisher of the generated class of the topic's type (serialised messages
        are published as they are), or None, with a warning, when it cannot be played."""
        if topic.message_encoding != "cdr":
            self.get_logger().warning(f"not playing {topic.name}: its serialization format "
                                      f"is '{topic.message_encoding}', not CDR")
            return None
        try:
            msg_class = ros_types.message_class(topic.type)
        except ros_types.MessageError as exc:
            self.get_logger().warning(f"not playing {topic.name}: {exc} (its package is not "
                                      "installed here)")
            return None
        qos = qos_profiles.playback_profile(topic.qos)
        return self.create_publisher(msg_class, topic.name, ros_types.to_rclpy(qos))

    def _service(self, name: str, action: Any) -> Any:
        def handle(_request: Any, response: Any) -> Any:
            action()
            response.success = True
            response.message = "paused" if self.playback.paused else "playing"
            self.get_logger().info(f"{name}: {response.message}")
            return response
        return handle

    # -- the playback thread ---------------------------------------------------------------
    def _run(self) -> None:
        try:
            self._prepare()
            while not self._stop.is_set():
                self._play_once()
                if not self.p["loop"] or self.reader.errors:
                    break
            if self.reader.errors:
                self.exit_code = 1
                for err in self.reader.errors:
                    self.get_logger().error(str(err))
            elapsed = time.monotonic() - self._started
            self.get_logger().info(f"played {self.played} messages in {elapsed:.3f} s "
                                   f"({self.played / max(elapsed, 1e-9):.0f} msg/s)")
            time.sleep(_DRAIN_S)
        except Exception as exc:  # noqa: BLE001 - reported, then the node stops
            if self._stop.is_set() or not self.context.ok():
                return  # a stop signal shut the context while a message was in flight
            self.exit_code = 1
            self.get_logger().error(f"playback failed: {exc}")
        finally:
            if not self._stop.is_set():
                self.context.try_shutdown()  # ends spin() in the main thread cleanly

    def _prepare(self) -> None:
        deadline = time.monotonic() + self.p["wait_for_subscribers"]
        while time.monotonic() < deadline and not self._stop.is_set():
            if all(p.get_subscription_count() for p in self._bag_publishers.values()):
                break
            time.sleep(0.05)
        if self.p["delay"]:
            self._stop.wait(self.p["delay"])
        # What exists now (type registry, DDS entities) lives until the end: keep it out of
        # the collector's full passes, tens of ms each, which would stall the schedule.
        gc.collect()
        gc.freeze()
        self._started = time.monotonic()

    def _play_once(self) -> None:
        if self._origin is None:
            return  # a bag without messages
        offset = int(self.p["start_offset"] * 1e9)
        start_ns = self._origin + offset
        clock_period = int(1e9 / self.p["clock"]) if self.p["clock"] else 0
        self._next_clock = 0
        with ReadAhead(self.reader.messages(set(self._bag_publishers),
                                            start_ns if offset else None),
                       size=lambda m: len(m.data)) as ahead:
            messages = iter(ahead)
            first = next(messages, None)  # the first chunk is read before the clock starts
            self.playback.start(start_ns, paused=self.playback.paused)  # as the user left it
            if first is None:
                return
            for msg in itertools.chain((first,), messages):
                if not self._wait_for(msg.log_time, clock_period):
                    return
                self._bag_publishers[msg.topic].publish(msg.data)
                self.playback.last_bag_ns = msg.log_time
                self.played += 1

    def _wait_for(self, bag_ns: int, clock_period: int) -> bool:
        """Sleep until bag time `bag_ns` is due, publishing /clock meanwhile; False when
        stopping."""
        while not self._stop.is_set():
            if clock_period:
                self._publish_clock(clock_period)
            wait = self.playback.wait_ns(bag_ns)
            if wait <= 0:
                return True
            if clock_period:
                wait = min(wait, max(self._next_clock - time.monotonic_ns(), 0))
            if wait > _SPIN_NS:
                time.sleep(min(wait - _SPIN_NS, 20_000_000) / 1e9)
            else:
                os.sched_yield()  # other threads and processes still get the CPU
        return False

    def _publish_clock(self, period: int) -> None:
        now = time.monotonic_ns()
        if now < self._next_clock:
            return
        self._next_clock = now + period
        t = self.playback.bag_now()
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(t, 1_000_000_000)
        self._clock_pub.publish(msg)

    def destroy_node(self) -> None:
        stop = getattr(self, "_stop", None)
        if stop is not None:
            stop.set()
            if self._thread is not threading.current_thread():
                self._thread.join(timeout=5)
        super().destroy_node()


EPILOG = """examples:
  player_node my_bag                             play a bag directory in real time
  player_node my_bag/my_bag_0.mcap --rate 2 --loop
  player_node my_bag --topics /hand/joint_states --remap /hand/joint_states:=/replay/js
  player_node my_bag --clock 100 --start-offset 5  also publish /clock, skip 5 s
  player_node my_bag --rate 0                    as fast as possible
Pause and resume: hand service call /hand_bag_player/toggle_paused std_srvs/srv/Trigger
A truncated or damaged bag plays up to the damage, then exits 1 naming the offset.
"""


def build_parser(prog: str = "player_node") -> argparse.ArgumentParser:
    parser = make_parser(prog, PlayerNode.__doc__ or "", EPILOG)
    parser.add_argument("bag", help="bag directory or .mcap file")
    parser.add_argument("-r", "--rate", type=float, help="speed factor (0: as fast as possible)")
    parser.add_argument("-l", "--loop", action="store_true", help="play again at the end")
    parser.add_argument("--start-offset", type=float, help="seconds into the bag to start")
    parser.add_argument("--topics", nargs="+", help="play only these topics")
    parser.add_argument("-e", "--regex", help="play only topics matching this regex")
    parser.add_argument("-x", "--exclude", help="skip topics matching this regex")
    parser.add_argument("-m", "--remap", nargs="+", default=[], metavar="FROM:=TO",
                        help="publish topic FROM on TO")
    parser.add_argument("--clock", type=float, nargs="?", const=40.0,
                        help="publish /clock at this rate, Hz (default 40 when given)")
    parser.add_argument("-d", "--delay", type=float, help="seconds to wait before playing")
    parser.add_argument("--wait-for-subscribers", type=float, metavar="SECONDS",
                        help="wait until every topic has a subscriber (at most SECONDS)")
    parser.add_argument("-p", "--start-paused", action="store_true",
                        help="start paused (resume with the ~/resume service)")
    return parser


def _parameters(ns: argparse.Namespace) -> tuple[dict, list[str]]:
    for rule in ns.remap:
        if ":=" not in rule:
            raise SystemExit(f"player: error: remap '{rule}' is not FROM:=TO")
    values = {"bag": ns.bag, "rate": ns.rate, "start_offset": ns.start_offset,
              "regex": ns.regex, "exclude": ns.exclude, "clock": ns.clock, "delay": ns.delay,
              "wait_for_subscribers": ns.wait_for_subscribers,
              "topics": ",".join(ns.topics) if ns.topics else None,
              "loop": ns.loop or None, "start_paused": ns.start_paused or None}
    remaps = [a for rule in ns.remap for a in ("-r", rule)]
    return {k: v for k, v in values.items() if v is not None}, remaps


def main(argv: Sequence[str] | None = None, prog: str = "player_node") -> int:
    return run_with_flags(PlayerNode, build_parser(prog), _parameters, argv, executable=prog)


if __name__ == "__main__":
    sys.exit(main())
