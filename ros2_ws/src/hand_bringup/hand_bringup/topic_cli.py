"""`hand topic list | echo | pub | hz | info`, after `ros2 topic`."""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from typing import Any

import hand_runtime as rt
from hand_bringup.cli_node import cli_node, list_names, usage_error, wait_for_type
from hand_runtime import convert, message_yaml, messages
from hand_runtime.messages import MessageError
from hand_runtime.names import InvalidNameError

EPILOG = """examples:
  hand topic list -t
  hand topic echo /hand/joint_states --once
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
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="verb", metavar="VERB", required=True)

    p = sub.add_parser("list", help="topics seen by DDS discovery")
    p.add_argument("-t", "--show-types", action="store_true", help="show each topic's type")
    _spin_time(p)
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("echo", help="print messages as YAML (or CSV)")
    p.add_argument("topic")
    p.add_argument("type", nargs="?", help="message type; discovered when left out")
    p.add_argument("--once", action="store_true", help="print one message and exit")
    p.add_argument("--csv", action="store_true", help="one comma-separated line per message")
    p.add_argument("--no-arr", action="store_true", help="print array lengths, not contents")
    p.add_argument("--timeout", type=float, default=None,
                   help="give up after this many seconds without a message (exit 1)")
    p.add_argument("--qos-reliability", choices=["reliable", "best_effort"], default=None,
                   help="reader reliability (default: best_effort if any publisher is, "
                   "else reliable, as ros2 topic echo adapts)")
    p.add_argument("--qos-durability", choices=["volatile", "transient_local"], default=None,
                   help="reader durability (default: transient_local if every publisher "
                   "is, else volatile); transient_local gets what latched publishers kept")
    p.add_argument("--qos-depth", type=int, default=None, help="reader history depth "
                   "(default 10)")
    _spin_time(p)
    p.set_defaults(func=cmd_echo)

    p = sub.add_parser("pub", help="publish a message given in YAML")
    p.add_argument("topic")
    p.add_argument("type", help="message type, e.g. std_msgs/msg/Bool")
    p.add_argument("values", nargs="?", default="{}", help='YAML, e.g. "{data: true}"')
    p.add_argument("-r", "--rate", type=float, default=1.0, help="publishing rate in Hz")
    p.add_argument("-1", "--once", action="store_true", help="publish one message and exit")
    p.add_argument("-t", "--times", type=int, default=0, help="publish this many, then exit")
    p.add_argument("-w", "--wait-matching-subscriptions", type=int, default=None,
                   help="wait for this many subscribers first (default 1 with --once)")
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
    _spin_time(p)
    p.set_defaults(func=cmd_hz)

    p = sub.add_parser("info", help="type and endpoint counts of a topic")
    p.add_argument("topic")
    p.add_argument("-v", "--verbose", action="store_true", help="QoS of each endpoint")
    _spin_time(p)
    p.set_defaults(func=cmd_info)


def _spin_time(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--spin-time", type=float, default=1.0,
                        help="seconds to wait for DDS discovery (default 1.0)")


def _check_name(name: str) -> str:
    from hand_runtime.names import expand_topic_name
    try:
        return expand_topic_name(name, "hand", "/")
    except InvalidNameError as exc:
        raise usage_error(str(exc)) from None


def _msg_class(type_name: str) -> Any:
    try:
        return rt.msg_type(type_name)
    except MessageError as exc:
        raise usage_error(str(exc)) from None


def cmd_list(args: argparse.Namespace) -> int:
    return list_names("topic", args.spin_time, args.show_types)


def cmd_echo(args: argparse.Namespace) -> int:
    topic = _check_name(args.topic)
    cls = _msg_class(args.type) if args.type else None
    with cli_node("topic") as node:
        type_name = args.type or wait_for_type(node, topic, max(args.spin_time, 5.0))
        if type_name is None:
            print(f"hand topic echo: could not determine the type of '{topic}': "
                  "no publisher seen; give the type as a second argument", file=sys.stderr)
            return 1
        cls = cls or _msg_class(type_name)
        full_type = messages.normalize_type_name(type_name)
        state = {"count": 0, "last": time.monotonic()}

        def show(data: Any) -> None:
            if args.once and state["count"]:
                return  # the rest of a batch that one spin delivered
            msg = convert.from_cdr(data, full_type)  # alike on rclpy and on DDS
            state["count"] += 1
            state["last"] = time.monotonic()
            if args.csv:
                print(",".join(_csv(v) for v in message_yaml.flatten(msg)), flush=True)
            else:
                print(message_yaml.to_yaml(msg, args.no_arr) + "\n---", flush=True)

        node.create_subscription(cls, topic, show, _echo_qos(node, topic, args), raw=True)
        while rt.ok() and not (args.once and state["count"]):
            if args.timeout and time.monotonic() - state["last"] > args.timeout:
                return 1
            rt.spin_once(node, timeout_sec=0.1)
    return 0


def _echo_qos(node: Any, topic: str, args: argparse.Namespace | None = None) -> Any:
    """Match what the publishers offer, as ros2 topic echo does; a policy given on the
    command line (--qos-reliability, --qos-durability, --qos-depth) wins."""
    infos = node.get_publishers_info_by_topic(topic)
    best_effort = any(i.qos_profile.reliability == rt.ReliabilityPolicy.BEST_EFFORT
                      for i in infos)
    latched = bool(infos) and all(
        i.qos_profile.durability == rt.DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    if args is not None and args.qos_reliability:
        best_effort = args.qos_reliability == "best_effort"
    if args is not None and args.qos_durability:
        latched = args.qos_durability == "transient_local"
    depth = args.qos_depth if args is not None and args.qos_depth else 10
    if depth < 1:
        raise usage_error(f"--qos-depth must be >= 1, got {depth}")
    return rt.QoSProfile(
        depth=depth,
        reliability=rt.ReliabilityPolicy.BEST_EFFORT if best_effort
        else rt.ReliabilityPolicy.RELIABLE,
        durability=rt.DurabilityPolicy.TRANSIENT_LOCAL if latched
        else rt.DurabilityPolicy.VOLATILE)


def _csv(value: Any) -> str:
    text = str(value)
    return f'"{text}"' if "," in text else text


def cmd_pub(args: argparse.Namespace) -> int:
    topic = _check_name(args.topic)
    cls = _msg_class(args.type)
    try:
        msg = message_yaml.from_yaml(messages.type_name_of(cls), args.values)
    except MessageError as exc:
        raise usage_error(str(exc)) from None
    if args.rate <= 0 or not math.isfinite(args.rate):
        raise usage_error(f"rate must be a positive number of Hz, got {args.rate}")
    times = 1 if args.once else args.times
    wait = args.wait_matching_subscriptions
    wait = (1 if times else 0) if wait is None else wait
    qos = rt.QoSProfile(
        depth=10,
        reliability=rt.ReliabilityPolicy[args.qos_reliability.upper()],
        durability=rt.DurabilityPolicy[args.qos_durability.upper()])
    with cli_node("topic") as node:
        pub = node.create_publisher(cls, topic, qos)
        if wait:
            print(f"Waiting for at least {wait} matching subscription(s)...", flush=True)
            while rt.ok() and pub.get_subscription_count() < wait:
                time.sleep(0.05)
            _settle_matching(pub)
        return _publish_loop(node, pub, convert.to_backend(msg, cls), args.rate, times)


def _settle_matching(pub: Any, quiet_s: float = 0.2, limit_s: float = 1.0) -> None:
    """Wait until no new subscription has matched for `quiet_s` (at most `limit_s`).

    Discovery on loopback matches a topic's readers in a burst, and each reader learns of
    the writer about when the writer learns of it. Published at the first match, a
    counted message (`--once`, an estop) misses the readers not matched yet, and reaches
    those whose side of the match lags only by a reliable retransmission, 100-200 ms
    later."""
    deadline = time.monotonic() + limit_s
    count, since = pub.get_subscription_count(), time.monotonic()
    while rt.ok() and time.monotonic() < deadline and time.monotonic() - since < quiet_s:
        time.sleep(0.02)
        now = pub.get_subscription_count()
        if now != count:
            count, since = now, time.monotonic()


def _publish_loop(node: Any, pub: Any, msg: Any, rate: float, times: int) -> int:
    print(f"publisher: beginning loop\npublishing #1: {msg}", flush=True)
    sent, period, next_t = 0, 1.0 / rate, time.monotonic()
    while rt.ok():
        pub.publish(msg)
        sent += 1
        if times and sent >= times:
            time.sleep(0.3)  # let reliable delivery finish before the writer goes away
            return 0
        next_t += period
        while rt.ok() and time.monotonic() < next_t:
            rt.spin_once(node, timeout_sec=max(0.0, min(0.1, next_t - time.monotonic())))
        if sent and sent % max(1, int(rate)) == 0:
            print(f"publishing #{sent + 1}", flush=True)
    return 0


def cmd_hz(args: argparse.Namespace) -> int:
    topic = _check_name(args.topic)
    with cli_node("topic") as node:
        type_name = wait_for_type(node, topic, max(args.spin_time, 5.0))
        if type_name is None:
            print(f"hand topic hz: no publisher of '{topic}' seen", file=sys.stderr)
            return 1
        stamps: list[float] = []
        # Best effort like `ros2 topic hz` (sensor-data QoS): measuring must not slow
        # the publisher down with acknowledgements.
        node.create_subscription(_msg_class(type_name), topic,
                                 lambda _m: stamps.append(time.monotonic()),
                                 rt.qos_profile_sensor_data, raw=True)
        start = last_report = time.monotonic()
        while rt.ok():
            rt.spin_once(node, timeout_sec=0.05)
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


def cmd_info(args: argparse.Namespace) -> int:
    topic = _check_name(args.topic)
    with cli_node("topic") as node:
        time.sleep(args.spin_time)
        pubs = node.get_publishers_info_by_topic(topic)
        subs = [s for s in node.get_subscriptions_info_by_topic(topic)]
        types = sorted({e.topic_type for e in [*pubs, *subs]})
        if not types:
            print(f"Unknown topic '{topic}'", file=sys.stderr)
            return 1
        print(f"Type: {', '.join(types)}\nPublisher count: {len(pubs)}\n"
              f"Subscription count: {len(subs)}")
        if args.verbose:
            for label, infos in (("Publisher", pubs), ("Subscription", subs)):
                for info in infos:
                    q = info.qos_profile
                    print(f"\n{label}: gid {bytes(info.endpoint_gid).hex()}\n  Reliability: "
                          f"{q.reliability.name}\n  Durability: {q.durability.name}\n"
                          f"  History depth: {q.depth}")
    return 0
