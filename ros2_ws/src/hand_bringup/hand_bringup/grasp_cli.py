"""`hand grasp <name>`: send one named grasp to the controller and exit (for scripts)."""

from __future__ import annotations

import argparse
import math
import textwrap
from typing import Any

from hand_bringup.cli_node import DDS_NOTE
from hand_runtime.cli_errors import UsageError

EPILOG = """\
Publishes one trajectory_msgs/msg/JointTrajectory on <ns>/joint_targets (reliable QoS):
every joint of the hand, one point reached after --duration seconds, with the grip as
feed-forward effort (N·m) when --grip is given. Waits for a subscriber (the controller),
waits for the matching to settle (a recorder gets it too), sends, waits until every
subscriber has acknowledged it, exits 0. Exits 1 when no subscriber appears within
--timeout.

grasps (joint angles in rad; `hand grasp --list` prints them with their sources):
  open  power  precision  pinch  cylindrical  top  lateral

examples:
  hand grasp --list
  hand grasp power                      close round the 2.75 cm sphere in 2 s
  hand grasp precision --duration 3 --grip 0.05
  hand grasp open --ns /left_hand       the hand running in namespace /left_hand
  hand grasp pinch --yaml               the message, for hand/ros2 topic pub

The same message by hand (what this command sends, shortened to one joint):
  hand topic pub --once /hand/joint_targets trajectory_msgs/msg/JointTrajectory \\
      "{joint_names: [index_mcp], points: [{positions: [1.2], time_from_start: {sec: 2}}]}"
"""


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "grasp", help="send a named grasp (open, power, precision, ...) to the controller",
        description="Send one named grasp to the hand's controller as a joint setpoint.",
        epilog=EPILOG + DDS_NOTE, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("name", nargs="?", help="the grasp: open, power, precision, pinch, "
                        "cylindrical, top or lateral")
    parser.add_argument("--list", action="store_true", help="list the grasps and exit")
    parser.add_argument("--duration", type=float, default=2.0, metavar="S",
                        help="seconds to reach the grasp (time_from_start; default 2.0)")
    parser.add_argument("--grip", type=float, default=None, metavar="N·m",
                        help="squeeze: the largest feed-forward joint torque, N·m "
                             "(default: none, position only)")
    parser.add_argument("--ns", default="/hand", help="the hand's namespace (default /hand)")
    parser.add_argument("--preset", default="pupin",
                        help="hand preset giving joint names and limits (default pupin)")
    parser.add_argument("--yaml", action="store_true",
                        help="print the message as one-line YAML for 'hand topic pub' or "
                             "'ros2 topic pub' and exit, sending nothing")
    parser.add_argument("--timeout", type=float, default=10.0, metavar="S",
                        help="give up when no subscriber appears in this time (default 10)")
    parser.set_defaults(func=cmd_grasp)


def _load(preset: str) -> Any:
    from hand_description import HandParameterError, load_hand

    try:
        return load_hand(preset)
    except (HandParameterError, FileNotFoundError, ValueError) as exc:
        raise UsageError(f"cannot load hand preset '{preset}': {exc}") from None


def list_grasps(hand: Any) -> str:
    from hand_bringup.grasp_library import GRASPS, max_grip, posture

    lines = []
    for name, grasp in GRASPS.items():
        q = posture(hand, grasp)
        moved = ", ".join(f"{j}={v:.2f}" for j, v in zip(hand.joint_names, q) if v)
        grip = max_grip(hand, name)
        lines += [f"{name:<12} {grasp.summary}",
                  f"{'':<12} source: {grasp.source}",
                  f"{'':<12} grip: up to {grip:.3f} N·m" if grip else f"{'':<12} grip: none",
                  *textwrap.wrap(moved or "all joints 0", 88, initial_indent=" " * 13,
                                 subsequent_indent=" " * 13), ""]
    return "\n".join(lines).rstrip()


def cmd_grasp(args: argparse.Namespace) -> int:
    from hand_bringup import joint_targets
    from hand_bringup.grasp_library import GraspError, grasp_setpoint

    hand = _load(args.preset)
    if args.list:
        print(list_grasps(hand))
        return 0
    if not args.name:
        raise UsageError("name a grasp, or --list to see them")
    if not (math.isfinite(args.duration) and args.duration >= 0):
        raise UsageError(f"--duration must be seconds >= 0, got {args.duration}")
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        raise UsageError(f"--timeout must be seconds > 0, got {args.timeout}")
    try:
        topic = joint_targets.topic(args.ns, "joint_targets")
        setpoint = grasp_setpoint(hand, args.name, args.grip)
    except (GraspError, ValueError) as exc:
        raise UsageError(str(exc)) from None
    msg = joint_targets.trajectory(setpoint.joint_names, setpoint.positions,
                                   setpoint.efforts, args.duration)
    if args.yaml:
        print(flow_yaml(msg))
        return 0
    return _send(topic, msg, args.timeout, args.name)


def flow_yaml(msg: Any, joint_names: str | None = None) -> str:
    """The JointTrajectory as one line of flow YAML (what `topic pub` takes on its command
    line); `joint_names` replaces the names list with that text (e.g. a shell "$J")."""
    def numbers(values: Any) -> str:
        return "[" + ", ".join(f"{v:.4g}" for v in values) + "]"

    point = msg.points[0]
    fields = [f"positions: {numbers(point.positions)}"]
    if len(point.effort):
        fields.append(f"effort: {numbers(point.effort)}")
    t = point.time_from_start
    fields.append(f"time_from_start: {{sec: {t.sec}, nanosec: {t.nanosec}}}")
    names = joint_names or "[" + ", ".join(msg.joint_names) + "]"
    return f"{{joint_names: {names}, points: [{{{', '.join(fields)}}}]}}"


def _send(topic: str, msg: Any, timeout: float, name: str) -> int:
    import sys

    from trajectory_msgs.msg import JointTrajectory

    from hand_bringup import joint_targets
    from hand_bringup.cli_node import cli_node, linger, wait_for_subscribers

    with cli_node("grasp") as node:
        pub = node.create_publisher(JointTrajectory, topic, joint_targets.TARGETS_QOS)
        # the controller and any recorder: all matched before the one message goes
        if not wait_for_subscribers(pub, 1, timeout):
            print(f"hand grasp: error: no subscriber on {topic} after {timeout:g} s; is "
                  f"the controller running in that namespace? (check with 'hand topic "
                  f"info {topic}')", file=sys.stderr)
            return 1
        pub.publish(msg)
        if not linger(pub):
            print(f"hand grasp: error: sent '{name}' on {topic} but the subscriber did not "
                  f"acknowledge it", file=sys.stderr)
            return 1
        point = msg.points[0]
        print(f"sent grasp '{name}' on {topic}: {len(msg.joint_names)} joints, reached in "
              f"{point.time_from_start.sec + point.time_from_start.nanosec / 1e9:g} s"
              + (f", grip up to {max(point.effort):.3f} N·m" if len(point.effort) else ""))
    return 0
