"""The player: publishes a bag's messages onto their topics with the recorded timing."""

from __future__ import annotations

import argparse
import gc
import itertools
import os
import signal
import sys
import threading
import time
from typing import Any, Sequence

import hand_runtime as rt
from hand_bag import qos_profiles, schemas
from hand_bag.bag_reader import BagReader, BagTopic
from hand_bag.node_cli import make_parser, run_with_flags
from hand_bag.playback_clock import BACK_STEP_NS, PlaybackClock
from hand_bag.read_ahead import ReadAhead
from hand_bag.recorder_node import _rt_profile
from hand_bag.selection import TopicSelection
from hand_runtime import messages

_DRAIN_S = 0.5  # after the last message, time for reliable readers to receive it
# The last stretch before a deadline is busy-waited (yielding the CPU): a sleep wakes up
# some 0.1 ms late even on an idle machine (timer slack), later on a busy one.
_SPIN_NS = 300_000


class PlayerNode(rt.Node):
    """Play an MCAP bag (a rosbag2 directory or an .mcap file) onto its topics (like
    ros2 bag play): recorded timing scaled by rate, QoS as recorded, optional /clock,
    pause and resume through the ~/pause, ~/resume and ~/toggle_paused services."""

    PARAMETERS = [
        rt.ParameterSpec("bag", "", "bag directory or .mcap file to play"),
        rt.ParameterSpec("rate", 1.0, "playback speed factor (0: as fast as possible)"),
        rt.ParameterSpec("loop", False, "start again at the end"),
        rt.ParameterSpec("start_offset", 0.0, "seconds into the bag to start at"),
        rt.ParameterSpec("topics", "", "topics to play, separated by commas or spaces "
                         "(empty with no regex: all)"),
        rt.ParameterSpec("regex", "", "also play topics matching this regular expression"),
        rt.ParameterSpec("exclude", "", "do not play topics matching this regular expression"),
        rt.ParameterSpec("clock", 0.0, "publish /clock from bag time at this rate, Hz "
                         "(0: off)"),
        rt.ParameterSpec("delay", 0.0, "seconds to wait after creating the publishers"),
        rt.ParameterSpec("wait_for_subscribers", 0.0, "wait up to this many seconds until "
                         "every topic has a subscriber"),
        rt.ParameterSpec("start_paused", False, "start paused (resume with ~/resume)"),
    ]

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("hand_bag_player", **kwargs)
        self.p = rt.declare_parameters(self, self.PARAMETERS)
        self.exit_code = 0
        if not self.p["bag"]:
            raise ValueError("no bag given (player_node BAG, or -p bag:=BAG)")
        if self.p["start_offset"] < 0 or self.p["clock"] < 0 or self.p["delay"] < 0:
            raise ValueError("start_offset, clock and delay must be >= 0")
        self.playback = PlaybackClock(self.p["rate"])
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
        self._clock_pub = self.create_publisher(
            rt.msg_type("rosgraph_msgs/msg/Clock"), "/clock", 10) if self.p["clock"] else None
        trigger = rt.srv_type("std_srvs/srv/Trigger")
        for name, action in (("pause", self.playback.pause), ("resume", self.playback.resume),
                             ("toggle_paused", self.playback.toggle)):
            self.create_service(trigger, f"~/{name}", self._service(name, action))
        self.played = 0
        # The play thread must get the GIL back promptly when a deadline comes (default
        # hand-off interval: 5 ms, the size of the timing budget).
        sys.setswitchinterval(0.0005)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="bag-player", daemon=True)
        self._thread.start()

    def _publisher(self, topic: BagTopic) -> Any:
        if topic.message_encoding != "cdr":
            self.get_logger().warn(f"not playing {topic.name}: encoding "
                                   f"'{topic.message_encoding}' is not CDR")
            return None
        try:
            msg_class = self._message_class(topic)
        except (messages.MessageError, ValueError, KeyError) as exc:
            self.get_logger().warn(f"not playing {topic.name}: {exc}")
            return None
        qos = qos_profiles.playback_profile(topic.qos)
        return self.create_publisher(msg_class, topic.name, _rt_profile(qos))

    @staticmethod
    def _message_class(topic: BagTopic) -> Any:
        try:
            return rt.msg_type(topic.type)
        except messages.MessageError:
            if rt.BACKEND != "dds" or not topic.schema_text:
                raise
        # A type we do not know: its definition travels in the bag's schema.
        schemas.register_schema(messages.registry().store, topic.type,
                                topic.schema_encoding, topic.schema_text)
        return rt.msg_type(topic.type)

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
            self.exit_code = 1
            self.get_logger().error(f"playback failed: {exc}")
        finally:
            if not self._stop.is_set():
                os.kill(os.getpid(), signal.SIGINT)  # end spin() in the main thread cleanly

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
        start, _end = self.reader.time_range()
        start_ns = start + int(self.p["start_offset"] * 1e9)
        clock_period = int(1e9 / self.p["clock"]) if self.p["clock"] else 0
        self._next_clock = 0
        with ReadAhead(self.reader.messages(set(self._bag_publishers), start_ns),
                       size=lambda m: len(m.data)) as ahead:
            messages = iter(ahead)
            first = next(messages, None)  # the first chunk is read before the clock starts
            self.playback.start(start_ns, paused=self.p["start_paused"] and not self.played)
            if first is None:
                return
            for msg in itertools.chain((first,), messages):
                if msg.log_time < self.playback.last_bag_ns - BACK_STEP_NS:
                    self._warn_back_step(msg.log_time, self.playback.last_bag_ns)
                if not self._wait_for(msg.log_time, clock_period):
                    return
                self._bag_publishers[msg.topic].publish(msg.data)
                self.playback.last_bag_ns = msg.log_time
                self.played += 1

    def _warn_back_step(self, bag_ns: int, last_ns: int) -> None:
        self.get_logger().warning(
            f"bag time goes back {1e-9 * (last_ns - bag_ns):.3f} s (to {1e-9 * bag_ns:.3f} s): "
            "recorded with use_sim_time across a sim reset? What follows is played as fast "
            "as it comes, in recorded order", throttle_duration_sec=5.0)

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
        msg = rt.msg_type("rosgraph_msgs/msg/Clock")()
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
