"""`hand topic list | echo | pub | hz | info`, after `ros2 topic`, on rclpy."""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from typing import Any

from hand_bringup.cli_node import (
    DDS_NOTE,     LINGER_S, add_spin_time, cli_node, linger, list_names, running, settled, topic_name,
    wait_for_subscribers, wait_for_type,
)
from hand_runtime import message_yaml
from hand_runtime.cli_errors import UsageError
from hand_runtime.type_names import MessageError, msg_type, type_name_of

EPILOG = """examples:
  hand topic list -t
  hand topic echo /hand/joint_states --once
  hand topic echo /hand/joint_states --field position --once
  hand topic echo /hand/tendon_forces --csv
  hand topic pub /hand/estop std_msgs/msg/Bool "{data: true}" --once
  hand topic pub -r 10 /hand/joint_targets trajectory_msgs/msg/JointTrajectory \\
      "{joint_names: [index_mcp], points: [{positions: [0.5]}]}"
  hand topic hz /hand/joint_states
  hand topic info /hand/joint_states -v
"""


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "topic", help="list, echo, publish and measure topics (like ros2 topic)",
        epilog=EPILOG + DDS_NOTE, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="verb", metavar="VERB", required=True)

    p = sub.add_parser("list", help="topics seen by DDS discovery")
    p.add_argument("-t", "--show-types", action="store_true", help="show each topic's type")
    add_spin_time(p)
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("echo", help="print messages as YAML (or CSV)")
    p.add_argument("topic")
    p.add_argument("type", nargs="?", help="message type; discovered when left out")
    p.add_argument("--once", action="store_true", help="print one message and exit")
    p.add_argument("--field", default=None, metavar="A.B",
                   help="print only this field; '.' selects sub-fields (header.stamp)")
    p.add_argument("--csv", action="store_true", help="one comma-separated line per message")
    p.add_argument("--no-arr", action="store_true", help="print array lengths, not contents")
    p.add_argument("--timeout", type=float, default=None,
                   help="give up after this many seconds without a message (exit 1)")
    p.add_argument("--qos-reliability", choices=["reliable", "best_effort"], default=None,
                   help="reader reliability (default: best_effort if any publisher is, "
                   "else reliable, as ros2 topic echo adapts; also when a best-effort "
                   "publisher appears later)")
    p.add_argument("--qos-durability", choices=["volatile", "transient_local"], default=None,
                   help="reader durability (default: transient_local if every publisher "
                   "is, else volatile); transient_local gets what latched publishers kept")
    p.add_argument("--qos-depth", type=int, default=None, help="reader history depth "
                   "(default 10)")
    add_spin_time(p)
    p.set_defaults(func=cmd_echo)

    p = sub.add_parser("pub", help="publish a message given in YAML")
    p.add_argument("topic")
    p.add_argument("type", help="message type, e.g. std_msgs/msg/Bool")
    p.add_argument("values", nargs="?", default="{}", help='YAML, e.g. "{data: true}"')
    p.add_argument("-r", "--rate", type=float, default=1.0, help="publishing rate in Hz")
    p.add_argument("-1", "--once", action="store_true", help="publish one message and exit")
    p.add_argument("-t", "--times", type=int, default=0, help="publish this many, then exit")
    p.add_argument("-w", "--wait-matching-subscriptions", type=int, default=None,
                   help="wait for this many subscribers first (default 1 with --once or "
                   "--times, else 0); then for the matching to settle")
    p.add_argument("--qos-reliability", choices=["reliable", "best_effort"],
                   default="reliable")
    p.add_argument("--qos-durability", choices=["volatile", "transient_local"],
                   default="volatile")
    p.set_defaults(func=cmd_pub)

    p = sub.add_parser("hz", help="average rate, jitter and period spread")
    p.add_argument("topic")
    p.add_argument("--window", "-w", type=int, default=10000, help="periods kept")
    p.add_argument("--duration", type=float, default=None,
                   help="stop after this many seconds (default: until Ctrl-C)")
    add_spin_time(p)
    p.set_defaults(func=cmd_hz)

    p = sub.add_parser("info", help="type and endpoint counts of a topic")
    p.add_argument("topic")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="node, QoS and GID of each endpoint")
    add_spin_time(p)
    p.set_defaults(func=cmd_info)


def _msg_class(type_name: str) -> Any:
    try:
        return msg_type(type_name)
    except MessageError as exc:
        raise UsageError(str(exc)) from None


def cmd_list(args: argparse.Namespace) -> int:
    return list_names("topic", args.spin_time, args.show_types)


def _field_path(cls: Any, field: str | None) -> list[str]:
    """--field as attribute names, checked on a default message (nested ones exist there)."""
    if field is None:
        return []
    path = [part for part in field.split(".") if part]
    value = cls()
    for depth, part in enumerate(path):
        if part not in getattr(type(value), "get_fields_and_field_types", dict)():
            raise UsageError(f"invalid field '{field}': {type_name_of(cls)} has no "
                             f"'{'.'.join(path[:depth + 1])}'")
        value = getattr(value, part)
    if not path:
        raise UsageError(f"invalid field '{field}'")
    return path


def cmd_echo(args: argparse.Namespace) -> int:
    import rclpy
    from rclpy.qos import ReliabilityPolicy

    topic = topic_name(args.topic)
    cls = _msg_class(args.type) if args.type else None
    with cli_node("topic") as node:
        type_name = args.type or wait_for_type(node, topic, max(args.spin_time or 0.0, 5.0))
        if type_name is None:
            print(f"hand topic echo: could not determine the type of '{topic}': "
                  "no publisher seen; give the type as a second argument", file=sys.stderr)
            return 1
        cls = cls or _msg_class(type_name)
        path = _field_path(cls, args.field)
        state = {"count": 0, "last": time.monotonic()}

        def show(msg: Any) -> None:
            if args.once and state["count"]:
                return  # the rest of a batch that one spin delivered
            for part in path:
                msg = getattr(msg, part)
            state["count"] += 1
            state["last"] = time.monotonic()
            if args.csv:
                print(",".join(_csv(v) for v in message_yaml.flatten(msg)), flush=True)
            else:  # a scalar field dumps as "0.5\n...": the end-of-document mark goes
                text = message_yaml.to_yaml(msg, args.no_arr).removesuffix("\n...")
                print(text + "\n---", flush=True)

        qos = _echo_qos(node, topic, args)
        sub = node.create_subscription(cls, topic, show, qos)
        # A reliable reader chosen before any publisher was seen never hears a best-effort
        # one that shows up later: then it becomes best effort (unless the user chose).
        adapt = args.qos_reliability is None and qos.reliability == ReliabilityPolicy.RELIABLE
        next_look = time.monotonic()
        while running() and not (args.once and state["count"]):
            if args.timeout and time.monotonic() - state["last"] > args.timeout:
                return 1
            rclpy.spin_once(node, timeout_sec=0.1)
            if adapt and time.monotonic() >= next_look:
                next_look = time.monotonic() + 0.5
                if any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
                       for i in node.get_publishers_info_by_topic(topic)):
                    node.destroy_subscription(sub)
                    qos.reliability, adapt = ReliabilityPolicy.BEST_EFFORT, False
                    sub = node.create_subscription(cls, topic, show, qos)
    return 0


def _echo_qos(node: Any, topic: str, args: argparse.Namespace) -> Any:
    """Match what the publishers offer, as ros2 topic echo does, once discovery has shown
    them; a policy given on the command line (--qos-reliability, --qos-durability,
    --qos-depth) wins."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    depth = args.qos_depth if args.qos_depth else 10
    if depth < 1:
        raise UsageError(f"--qos-depth must be >= 1, got {depth}")
    infos: list[Any] = []
    if not (args.qos_reliability and args.qos_durability):
        def offered() -> list[tuple[Any, ...]]:
            return sorted((tuple(i.endpoint_gid), i.qos_profile.reliability,
                           i.qos_profile.durability)
                          for i in node.get_publishers_info_by_topic(topic))
        settled(node, offered, args.spin_time, ready=lambda: bool(offered()))
        infos = node.get_publishers_info_by_topic(topic)
    # no publisher seen yet: reliable (what a one-shot publisher retransmits to), and
    # cmd_echo turns it best effort if a best-effort publisher shows up
    best_effort = any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
                      for i in infos)
    latched = bool(infos) and all(
        i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    if args.qos_reliability:
        best_effort = args.qos_reliability == "best_effort"
    if args.qos_durability:
        latched = args.qos_durability == "transient_local"
    return QoSProfile(
        depth=depth,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def _csv(value: Any) -> str:
    text = str(value)
    return f'"{text}"' if "," in text else text


def cmd_pub(args: argparse.Namespace) -> int:
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    topic = topic_name(args.topic)
    cls = _msg_class(args.type)
    try:
        msg = message_yaml.from_yaml(type_name_of(cls), args.values)
    except MessageError as exc:
        raise UsageError(str(exc)) from None
    if args.rate <= 0 or not math.isfinite(args.rate):
        raise UsageError(f"rate must be a positive number of Hz, got {args.rate}")
    times = 1 if args.once else args.times
    wait = args.wait_matching_subscriptions
    wait = (1 if times else 0) if wait is None else wait
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy[args.qos_reliability.upper()],
                     durability=DurabilityPolicy[args.qos_durability.upper()])
    with cli_node("topic") as node:
        pub = node.create_publisher(cls, topic, qos)
        if wait:
            print(f"Waiting for at least {wait} matching subscription(s)...", flush=True)
            wait_for_subscribers(pub, wait)
        return _publish_loop(node, pub, msg, args.rate, times)


def _publish_loop(node: Any, pub: Any, msg: Any, rate: float, times: int) -> int:
    import rclpy

    print(f"publisher: beginning loop\npublishing #1: {msg}", flush=True)
    sent, period, next_t = 0, 1.0 / rate, time.monotonic()
    while running():
        pub.publish(msg)
        sent += 1
        if times and sent >= times:
            if not linger(pub):  # a note, not a failure: see LINGER_S
                print(f"hand topic pub: not every subscriber of {pub.topic_name} "
                      f"acknowledged within {LINGER_S:g} s (one that left at once, such as "
                      "an echo --once, takes its acknowledgement with it)", file=sys.stderr)
            return 0
        next_t += period
        while running() and time.monotonic() < next_t:
            rclpy.spin_once(node, timeout_sec=max(0.0, min(0.1, next_t - time.monotonic())))
        if sent % max(1, int(rate)) == 0:
            print(f"publishing #{sent + 1}", flush=True)
    return 0


def cmd_hz(args: argparse.Namespace) -> int:
    import rclpy
    from rclpy.qos import qos_profile_sensor_data

    topic = topic_name(args.topic)
    with cli_node("topic") as node:
        type_name = wait_for_type(node, topic, max(args.spin_time or 0.0, 5.0))
        if type_name is None:
            print(f"hand topic hz: no publisher of '{topic}' seen", file=sys.stderr)
            return 1
        stamps: list[float] = []
        # Raw and best effort, like `ros2 topic hz`: no deserialising, and measuring must
        # not slow the publisher down with acknowledgements.
        node.create_subscription(_msg_class(type_name), topic,
                                 lambda _data: stamps.append(time.monotonic()),
                                 qos_profile_sensor_data, raw=True)
        start = last_report = time.monotonic()
        while running():
            rclpy.spin_once(node, timeout_sec=0.05)
            now = time.monotonic()
            if now - last_report >= 1.0:
                last_report = now
                print(hz_report(stamps[-args.window - 1:]), flush=True)
            if args.duration and now - start >= args.duration:
                break
    return 0


def hz_report(stamps: list[float]) -> str:
    """`ros2 topic hz` style: average rate, min/max period, std dev (the jitter)."""
    if len(stamps) < 2:
        return "no new messages"
    periods = [b - a for a, b in zip(stamps, stamps[1:])]
    mean = statistics.fmean(periods)
    std = statistics.pstdev(periods)
    return (f"average rate: {1.0 / mean:.3f}\n\tmin: {min(periods):.3f}s "
            f"max: {max(periods):.3f}s std dev (jitter): {std:.5f}s window: {len(stamps)}")


_UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"  # rmw's name for an endpoint's node not yet known


def cmd_info(args: argparse.Namespace) -> int:
    topic = topic_name(args.topic)
    with cli_node("topic") as node:
        def endpoints() -> tuple[list[Any], list[Any]]:
            return (node.get_publishers_info_by_topic(topic),
                    node.get_subscriptions_info_by_topic(topic))
        def known() -> bool:  # an endpoint is seen before its node's name is
            found = [*endpoints()[0], *endpoints()[1]]
            return bool(found) and all(e.node_name != _UNKNOWN_NODE for e in found)
        pubs, subs = settled(node, endpoints, args.spin_time, ready=known)
        types = sorted({e.topic_type for e in [*pubs, *subs]})
        if not types:
            print(f"Unknown topic '{topic}'", file=sys.stderr)
            return 1
        # laid out as `ros2 topic info [-v]` prints it (rclpy's TopicEndpointInfo text)
        end = "\n\n" if args.verbose else "\n"
        print(f"Type: {types[0] if len(types) == 1 else types}", end=end)
        print(f"Publisher count: {len(pubs)}", end=end)
        for info in pubs if args.verbose else ():
            print(info, end=end)
        print(f"Subscription count: {len(subs)}", end=end)
        for info in subs if args.verbose else ():
            print(info, end=end)
    return 0
