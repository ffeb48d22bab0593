"""`hand teleop`: a curses terminal UI that drives the hand from the keyboard.

The shell around :class:`hand_bringup.teleop_state.Teleop`: it reads keys, publishes the
setpoints on ``<ns>/joint_targets`` and estop on ``<ns>/estop``, and shows
``<ns>/joint_states`` and ``<ns>/tendon_forces`` live. curses.wrapper restores the
terminal on every way out: q, Ctrl-C and SIGTERM (rclpy's handlers shut the context down,
which ends the loop; the exit code is then 130 or 143) and exceptions.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from typing import Any

from hand_bringup.cli_node import DDS_NOTE
from hand_bringup.teleop_state import help_text
from hand_runtime.cli_errors import UsageError

EPILOG = """\
keys (also shown on screen):
{keys}

topics (<ns> is --ns, default /hand):
  publishes  <ns>/joint_targets  trajectory_msgs/msg/JointTrajectory, reliable: every joint,
                                 one point (time_from_start: --jog-time for a jog,
                                 --duration for open/close and grasps)
  publishes  <ns>/estop          std_msgs/msg/Bool, reliable + transient local
  shows      <ns>/joint_states   sensor_msgs/msg/JointState (measured angles, rad)
  shows      <ns>/tendon_forces  sensor_msgs/msg/JointState (effort = tension, N)
  shows      <ns>/estop          (so it starts knowing whether estop is on)

Targets start at the measured angles (jogs wait for the first joint_states) and are
clamped to the joint limits. While estop is on no targets are sent. It needs a
terminal: for scripts use `hand grasp <name>` or `hand topic pub` (docs/teleoperation.md: the messages).

examples:
  hand teleop
  hand teleop --ns /left_hand --grip 0.05
"""


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "teleop", help="drive the hand from the keyboard (curses terminal UI)",
        description="Jog joints, open/close fingers, call named grasps and toggle estop "
                    "from the keyboard, watching the joint angles and tendon tensions.",
        epilog=EPILOG.format(keys=help_text()) + DDS_NOTE,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ns", default="/hand", help="the hand's namespace (default /hand)")
    parser.add_argument("--preset", default="pupin",
                        help="hand preset giving joint names and limits (default pupin)")
    parser.add_argument("--step", type=float, default=0.05, metavar="RAD",
                        help="jog step, rad (default 0.05; [ and ] change it)")
    parser.add_argument("--jog-time", type=float, default=0.3, metavar="S",
                        help="time_from_start of a jog, s (default 0.3)")
    parser.add_argument("--duration", type=float, default=2.0, metavar="S",
                        help="time_from_start of open/close and grasps, s (default 2.0)")
    parser.add_argument("--grip", type=float, default=None, metavar="N·m",
                        help="grasps squeeze with this largest feed-forward torque, N·m "
                             "(default: none)")
    parser.set_defaults(func=cmd_teleop)


def cmd_teleop(args: argparse.Namespace) -> int:
    if not (sys.stdout.isatty() and sys.stdin.isatty()):
        which = "stdout" if not sys.stdout.isatty() else "stdin"
        raise UsageError(f"hand teleop needs an interactive terminal, but {which} is not "
                         "one; from a script use 'hand grasp <name>' or 'hand topic pub' instead")
    for name in ("step", "jog_time", "duration"):
        value = getattr(args, name)
        if not (math.isfinite(value) and value >= 0) or (name == "step" and value == 0):
            raise UsageError(f"--{name.replace('_', '-')} must be a positive number, "
                             f"got {value}")
    from hand_bringup import joint_targets
    from hand_bringup.grasp_cli import _load
    from hand_bringup.grasp_library import GraspError, grip_efforts, get_grasp, posture
    from hand_bringup.teleop_state import Teleop

    hand = _load(args.preset)
    try:
        topics = {n: joint_targets.topic(args.ns, n) for n in
                  ("joint_targets", "estop", "joint_states", "tendon_forces")}
        if args.grip is not None:  # refuse an impossible grip now, not at the first grasp
            grasp = get_grasp("power")
            grip_efforts(hand, grasp, posture(hand, grasp), args.grip)
    except (GraspError, ValueError) as exc:
        raise UsageError(str(exc)) from None
    teleop = Teleop(hand, step=args.step, jog_time=args.jog_time, grasp_time=args.duration,
                    grip=args.grip)
    os.environ.setdefault("ESCDELAY", "25")  # Esc quits at once, not after curses' 1 s
    import curses

    from hand_bringup.cli_node import cli_node

    with cli_node("teleop") as node:
        shell = _Shell(node, teleop, topics, args.ns)
        try:
            curses.wrapper(shell.loop)
        finally:  # also after a signal: the terminal is back by now
            print(f"hand teleop: sent {shell.sent} setpoint(s); estop "
                  f"{'ON' if teleop.estop else 'off'}")
    return 0


_KEYS = {"KEY_UP": "UP", "KEY_DOWN": "DOWN", "KEY_LEFT": "LEFT", "KEY_RIGHT": "RIGHT",
         "KEY_BTAB": "BTAB", "KEY_RESIZE": "RESIZE", "\t": "TAB", "\x1b": "ESC",
         "^I": "TAB", "^[": "ESC"}


class _Shell:
    """Wires Teleop to the topics and the screen."""

    def __init__(self, node: Any, teleop: Any, topics: dict[str, str], ns: str) -> None:
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Bool
        from trajectory_msgs.msg import JointTrajectory

        from hand_bringup import joint_targets
        from hand_runtime.estop import LATCHED, subscribe_any_durability

        self.node, self.teleop, self.ns = node, teleop, ns
        self.sent = 0
        self.measured: dict[str, float] | None = None
        self.tensions: dict[str, float] | None = None
        self.last_joints = -math.inf
        self.targets_pub = node.create_publisher(JointTrajectory, topics["joint_targets"],
                                                 joint_targets.TARGETS_QOS)
        self.estop_pub = node.create_publisher(Bool, topics["estop"], LATCHED)
        # best effort reads both kinds of publisher, and a slow screen never holds them up
        node.create_subscription(JointState, topics["joint_states"], self._on_joints,
                                 qos_profile_sensor_data)
        node.create_subscription(JointState, topics["tendon_forces"], self._on_tendons,
                                 qos_profile_sensor_data)
        subscribe_any_durability(node, Bool, topics["estop"], self._on_estop)

    def _on_joints(self, msg: Any) -> None:
        if len(msg.position) == len(msg.name):
            self.measured = dict(zip(msg.name, (float(p) for p in msg.position)))
            self.last_joints = time.monotonic()
            self.teleop.seed(self.measured)

    def _on_tendons(self, msg: Any) -> None:
        if len(msg.effort) == len(msg.name):
            self.tensions = dict(zip(msg.name, (float(f) for f in msg.effort)))

    def _on_estop(self, msg: Any) -> None:
        self.teleop.estop = bool(msg.data)  # someone else's estop counts too

    def loop(self, screen: Any) -> None:
        import curses

        import rclpy
        from std_msgs.msg import Bool

        from hand_bringup import joint_targets
        from hand_bringup.cli_node import running

        try:
            curses.curs_set(0)
        except curses.error:
            pass  # terminals without cursor control still work
        screen.keypad(True)
        screen.timeout(50)  # redraw at 20 Hz while no key is pressed
        while running():
            rclpy.spin_once(self.node, timeout_sec=0.0)
            self._draw(screen)
            try:
                key = screen.get_wch()
            except curses.error:
                continue  # no key within the timeout
            name = curses.keyname(key).decode() if isinstance(key, int) else key
            action = self.teleop.key(_KEYS.get(name, name))
            if action.kind == "quit":
                return
            if action.kind == "estop":
                self.estop_pub.publish(Bool(data=action.estop))
            elif action.kind == "send":
                t = self.teleop
                self.targets_pub.publish(joint_targets.trajectory(
                    t.names, t.targets, action.efforts, action.duration))
                self.sent += 1
                if self.targets_pub.get_subscription_count() == 0:
                    t.status += " (no subscriber on joint_targets yet)"

    def _draw(self, screen: Any) -> None:
        import curses

        # a hand that stopped publishing shows "-", not its last angles as if live
        fresh = time.monotonic() - self.last_joints < 1.0
        lines = self.teleop.screen(self.measured if fresh else None,
                                   self.tensions if fresh else None, self.ns,
                                   self.targets_pub.get_subscription_count())
        screen.erase()
        height, width = screen.getmaxyx()
        for row, line in enumerate(lines[:height]):
            try:
                attr = curses.A_REVERSE if row == 0 and self.teleop.estop else 0
                screen.addnstr(row, 0, line, max(0, width - 1), attr)
            except curses.error:
                pass  # a terminal smaller than the UI shows what fits
        screen.refresh()
