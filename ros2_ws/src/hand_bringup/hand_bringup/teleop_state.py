"""The teleoperation core behind `hand teleop`: keys in, setpoints and estop out; no middleware.

:class:`Teleop` holds the selection (finger, joint), the joint targets and the jog step;
:meth:`Teleop.key` turns one key into an :class:`Action` (send a setpoint, toggle estop,
quit, or nothing) and :meth:`Teleop.screen` draws the state as text lines. Targets are
clamped to the hand's joint limits, so no key sequence commands past a limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hand_bringup.grasp_library import GRASPS, GraspError, get_grasp, grasp_setpoint, posture
from hand_description import HandModel

# key -> (what it does), in the order of the on-screen help and `hand teleop --help`
KEY_HELP: list[tuple[str, str]] = [
    ("1-6, Tab", "pick thumb, index, middle, ring, little, wrist (Shift-Tab back)"),
    ("Up/Down, k/j", "pick a joint of that finger"),
    ("Right/Left, l/h, +/-", "jog the joint by one step (+ flexes)"),
    ("[ ]", "halve / double the jog step"),
    ("c / o", "close / open the selected finger"),
    ("O P R N C T L", "grasp: open power precision pinch cylindrical top lateral"),
    ("e, Space", "toggle estop"),
    ("q, Esc", "quit (Ctrl-C too)"),
]

GRASP_KEYS = {"O": "open", "P": "power", "R": "precision", "N": "pinch",
              "C": "cylindrical", "T": "top", "L": "lateral"}
WRIST = "wrist"
STEP_RANGE = (0.005, 0.5)  # rad


@dataclass(frozen=True)
class Action:
    """What the shell does after a key: send targets, set estop, quit, or nothing."""

    kind: str  # "send", "estop", "quit", "none"
    duration: float = 0.0  # s, for "send"
    efforts: np.ndarray | None = None  # N·m, for "send" of a grasp with a grip
    estop: bool = False  # the new estop state, for "estop"


class Teleop:
    """Selection, targets and jog step of one teleoperated hand."""

    def __init__(self, hand: HandModel, step: float = 0.05, jog_time: float = 0.3,
                 grasp_time: float = 2.0, grip: float | None = None) -> None:
        self.hand = hand
        self.names = list(hand.joint_names)
        self.lower, self.upper = hand.joint_limits[:, 0], hand.joint_limits[:, 1]
        self.groups: list[tuple[str, list[int]]] = []
        for finger in hand.finger_names:
            idx = [i for i, n in enumerate(self.names) if n.startswith(f"{finger}_")]
            if idx:
                self.groups.append((finger, idx))
        rest = [i for i in range(len(self.names)) if all(i not in g for _, g in self.groups)]
        if rest:
            self.groups.append((WRIST, rest))
        self.group = 0
        self.joint = 0
        self.step = float(np.clip(step, *STEP_RANGE))
        self.jog_time = jog_time
        self.grasp_time = grasp_time
        self.grip = grip
        # Start where the hand is: jogs wait for the first joint_states to seed the
        # targets (a jog from zeros would snap every other joint to 0).
        self.targets = np.clip(np.zeros(len(self.names)), self.lower, self.upper)
        self.seeded = False
        self.estop = False
        self.status = "ready"

    # -- inputs from the hand -------------------------------------------------------------
    def seed(self, measured: dict[str, float]) -> None:
        """Take the first measured joint angles as the targets (once, before any command)."""
        if self.seeded:
            return
        for i, name in enumerate(self.names):
            value = measured.get(name)
            if value is not None and np.isfinite(value):
                self.targets[i] = value
        self.targets = np.clip(self.targets, self.lower, self.upper)
        self.seeded = True

    # -- selection ------------------------------------------------------------------------
    @property
    def group_name(self) -> str:
        return self.groups[self.group][0]

    @property
    def joint_index(self) -> int:
        return self.groups[self.group][1][self.joint]

    @property
    def joint_name(self) -> str:
        return self.names[self.joint_index]

    def _pick_group(self, group: int) -> Action:
        self.group = group % len(self.groups)
        self.joint = min(self.joint, len(self.groups[self.group][1]) - 1)
        self.status = f"{self.group_name} selected"
        return Action("none")

    # -- keys -----------------------------------------------------------------------------
    def key(self, key: str) -> Action:
        """One key (a character, or UP DOWN LEFT RIGHT TAB BTAB ESC) -> the Action."""
        if key in ("q", "ESC"):
            return Action("quit")
        if key in ("e", " "):
            self.estop = not self.estop
            self.status = "ESTOP ON: servos limp" if self.estop else "estop released"
            return Action("estop", estop=self.estop)
        if key in ("RESIZE", ""):
            return Action("none")  # the shell redraws at the new size
        if len(key) == 1 and key in "123456789" and int(key) <= len(self.groups):
            return self._pick_group(int(key) - 1)
        if key == "TAB":
            return self._pick_group(self.group + 1)
        if key == "BTAB":
            return self._pick_group(self.group - 1)
        if key in ("UP", "k", "DOWN", "j"):
            n = len(self.groups[self.group][1])
            self.joint = (self.joint + (-1 if key in ("UP", "k") else 1)) % n
            self.status = f"{self.joint_name} selected"
            return Action("none")
        if key in ("[", "]"):
            self.step = float(np.clip(self.step * (0.5 if key == "[" else 2.0), *STEP_RANGE))
            self.status = f"step {self.step:.3f} rad"
            return Action("none")
        if key in ("RIGHT", "l", "+", "=", "LEFT", "h", "-"):
            return self._jog(+1 if key in ("RIGHT", "l", "+", "=") else -1)
        if key in ("c", "o"):
            return self._finger(close=key == "c")
        if key in GRASP_KEYS:
            return self._grasp(GRASP_KEYS[key])
        self.status = f"key {key!r} does nothing (help below)"
        return Action("none")

    def _send(self, duration: float, efforts: np.ndarray | None = None) -> Action:
        if self.estop:
            self.status += " -- NOT sent: estop is on (press e)"
            return Action("none")
        return Action("send", duration=duration, efforts=efforts)

    def _unseeded(self) -> bool:
        if not self.seeded:
            self.status = ("no joint_states yet: jog and open/close move from the measured "
                           "angles (grasps and estop work)")
        return not self.seeded

    def _jog(self, sign: int) -> Action:
        if self._unseeded():
            return Action("none")
        i = self.joint_index
        wanted = self.targets[i] + sign * self.step
        self.targets[i] = float(np.clip(wanted, self.lower[i], self.upper[i]))
        at_limit = " (at its limit)" if self.targets[i] != wanted else ""
        self.status = f"{self.names[i]} -> {self.targets[i]:+.3f} rad{at_limit}"
        return self._send(self.jog_time)

    def _finger(self, close: bool) -> Action:
        name, idx = self.groups[self.group]
        if name == WRIST:
            self.status = "open/close is for fingers; jog the wrist joints instead"
            return Action("none")
        if self._unseeded():
            return Action("none")
        closed = posture(self.hand, get_grasp("power"))
        for i in idx:
            self.targets[i] = closed[i] if close else 0.0
        self.targets = np.clip(self.targets, self.lower, self.upper)
        self.status = f"{'closing' if close else 'opening'} {name}"
        return self._send(self.grasp_time)

    def _grasp(self, name: str) -> Action:
        try:
            setpoint = grasp_setpoint(self.hand, name, self.grip if name != "open" else None)
        except GraspError as exc:
            self.status = f"grasp {name} not sent: {exc}"
            return Action("none")
        self.targets = setpoint.positions.copy()
        self.status = f"grasp {name}" + (f", grip {self.grip:g} N·m" if self.grip and
                                          name != "open" else "")
        return self._send(self.grasp_time, setpoint.efforts)

    # -- drawing --------------------------------------------------------------------------
    def screen(self, measured: dict[str, float] | None, tensions: dict[str, float] | None,
               ns: str = "/hand", listeners: int | None = None) -> list[str]:
        """The whole UI as text: a header, one row per finger, the status line, the keys.
        `listeners`: how many subscribers the setpoints have (the controller, a recorder),
        so an operator sees whether anyone hears them."""
        cols = ["abd", "mcp", "pip", "dip"]
        estop = "ESTOP ON" if self.estop else "estop off"
        heard = "" if listeners is None else \
            f"  joint_targets: {listeners} subscriber{'' if listeners == 1 else 's'}"
        lines = [f"hand teleop  {ns}  [{estop}]  step {self.step:.3f} rad  "
                 f"grip {self.grip if self.grip else 0:g} N·m{heard}",
                 "cells: target / measured rad, tendon tension N" +
                 ("" if measured is not None else "   (no joint_states in the last second)"),
                 f"  {'':<7}" + "".join(f"{c:<18}" for c in cols)]
        for g, (name, idx) in enumerate(self.groups):
            cells = []
            for i in idx:
                joint = self.names[i]
                mark = ">" if g == self.group and i == self.joint_index else " "
                meas = measured.get(joint) if measured else None
                tension = tensions.get(f"{joint}_tendon") if tensions else None
                cell = (f"{mark}{self.targets[i]:+.2f}/" +
                        (f"{meas:+.2f}" if meas is not None else "  -  ") +
                        (f" {tension:4.1f}" if tension is not None else ""))
                if name == WRIST:
                    short = joint.rpartition("_")[2][:5]  # roll, yaw, pitch
                    cell = f"{mark}{short} {cell[1:]}"
                cells.append(f"{cell:<18}")
            sel = "*" if g == self.group else " "
            lines.append(f"{sel} {name:<7}" + "".join(cells))
        lines += ["", f"selected: {self.joint_name}  [{self.lower[self.joint_index]:+.2f}, "
                      f"{self.upper[self.joint_index]:+.2f}] rad   {self.status}", "", "keys:"]
        lines += [f"  {k:<22} {what}" for k, what in KEY_HELP]
        return lines


def help_text() -> str:
    """The key table for `hand teleop --help`."""
    return "\n".join(f"  {k:<22} {what}" for k, what in KEY_HELP)


__all__ = ["Action", "GRASPS", "GRASP_KEYS", "KEY_HELP", "Teleop", "help_text"]
