"""Named grasps: joint setpoints (and an optional grip effort) for teleoperation and scripts.

A plain core, no middleware: ``grasp_setpoint(hand, "power", grip=0.05)`` gives the joint
names, positions (rad) and feed-forward efforts (N·m) of one trajectory point, in the
hand's fixed joint order (hand_description). ``hand grasp`` and ``hand teleop`` publish them on
``/hand/joint_targets``; the controller tracks the positions and adds the efforts.

Postures are per joint kind (``abd mcp pip dip``) per finger; wrist and forearm stay at 0.
Where they come from:

- cylindrical, from the top, lateral: the three motions captured in the Pupin hand paper
  (seed 003, "Few typical hand motions were analyzed -- cylindrical grasp, grasp of object
  from top position and lateral grasp").
- power (prehensile) and precision around a sphere of radius 2.75 cm (seed 004,
  musculoskeletal hand in Modelica): power is the posture ``hand_sim.scripted_grasp``
  shows holding that sphere in the simulator; precision flexes mainly the proximal
  joints so that only the distal phalanges touch ("only the proximal phalanges were
  actuated, and the object was located closer to the distal phalanges").
- pinch: the fingertip grasp of a light (1 g) object of the human-hand model (seed 000),
  here between the thumb and index fingertips.

The grip effort is tendon-feasible by construction: the same tension on each squeezing
tendon, mapped to joint torques through the routing, tau = P(q) f (seed 003 eq. (2)),
scaled so that the largest joint torque equals ``grip``. A grip that would need more than
the hand's tendon tension limit is refused (:class:`GraspError`), never clipped silently.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hand_description import HandModel
from hand_sim.scripted_grasp import FINGER_POSTURE, THUMB_POSTURE

Posture = dict[str, dict[str, float]]  # finger -> joint kind -> rad
FINGERS = ("thumb", "index", "middle", "ring", "little")
_LONG = ("index", "middle", "ring", "little")


def _same(kinds: dict[str, float], fingers: tuple[str, ...] = _LONG) -> Posture:
    return {f: dict(kinds) for f in fingers}


@dataclass(frozen=True)
class Grasp:
    """One named grasp: its posture, which tendons squeeze, and where it comes from."""

    name: str
    summary: str
    source: str
    posture: Posture
    squeeze: dict[str, tuple[str, ...]] = field(default_factory=dict)  # finger -> joint kinds

    def position(self, joint: str) -> float:
        """Target angle (rad) for one joint name; 0 for joints the grasp does not move."""
        finger, _, kind = joint.partition("_")
        return float(self.posture.get(finger, {}).get(kind, 0.0))


# Angles in rad. Precision and pinch were fitted on the pupin geometry (least squares on
# the fingertip sites): precision puts all five fingertip pads on one 2.75 cm sphere,
# pinch brings the thumb and index tips together. Every angle lies inside the pupin
# preset's limits (abd 0..0.35, thumb abd 0..1.0, mcp/pip 0..1.57, dip 0..1.22), checked by
# test_grasp_library.py.
GRASPS: dict[str, Grasp] = {g.name: g for g in (
    Grasp("open", "every joint at 0: fingers straight, thumb beside the palm", "neutral",
          {}),
    Grasp("power", "prehensile grasp of the 2.75 cm sphere in the palm, all five fingers",
          "seed 004 (prehensile); posture of hand_sim.scripted_grasp",
          {**_same(FINGER_POSTURE), "thumb": dict(THUMB_POSTURE)},
          {**{f: ("mcp", "pip", "dip") for f in _LONG}, "thumb": ("abd", "mcp", "pip", "dip")}),
    Grasp("precision", "precision grasp of the 2.75 cm sphere with the fingertips",
          "seed 004 (precision: proximal joints flex, distal phalanges touch)",
          {**_same({"mcp": 1.04, "pip": 0.47, "dip": 0.31}, ("index", "middle")),
           "ring": {"mcp": 1.01, "pip": 0.46, "dip": 0.3},
           "little": {"mcp": 1.1, "pip": 0.5, "dip": 0.32},
           "thumb": {"abd": 0.85, "mcp": 0.7, "pip": 0.47, "dip": 0.27}},
          {**{f: ("mcp",) for f in _LONG}, "thumb": ("abd", "mcp")}),
    Grasp("pinch", "fingertip pinch of a light object between thumb and index",
          "seed 000 (fingertip grasp of a 1 g object)",
          {"index": {"mcp": 1.21, "pip": 0.99, "dip": 0.53},
           **_same({"mcp": 0.3, "pip": 0.3, "dip": 0.2}, ("middle", "ring", "little")),
           "thumb": {"abd": 0.76, "mcp": 0.78, "pip": 0.47, "dip": 0.34}},
          {"index": ("mcp", "pip", "dip"), "thumb": ("abd", "mcp", "pip", "dip")}),
    Grasp("cylindrical", "fingers wrapped round a cylinder, thumb closing over them",
          "seed 003 (cylindrical grasp)",
          {**_same({"mcp": 0.9, "pip": 1.0, "dip": 0.6}),
           "thumb": {"abd": 0.7, "mcp": 0.6, "pip": 0.6, "dip": 0.4}},
          {**{f: ("mcp", "pip", "dip") for f in _LONG}, "thumb": ("abd", "mcp", "pip", "dip")}),
    Grasp("top", "object taken from above: fingers spread and curled, thumb opposed",
          "seed 003 (grasp of an object from the top)",
          {"index": {"abd": 0.0, "mcp": 0.8, "pip": 0.7, "dip": 0.4},
           "middle": {"abd": 0.1, "mcp": 0.8, "pip": 0.7, "dip": 0.4},
           "ring": {"abd": 0.2, "mcp": 0.8, "pip": 0.7, "dip": 0.4},
           "little": {"abd": 0.3, "mcp": 0.8, "pip": 0.7, "dip": 0.4},
           "thumb": {"abd": 1.0, "mcp": 0.5, "pip": 0.4, "dip": 0.3}},
          {**{f: ("mcp", "pip", "dip") for f in _LONG}, "thumb": ("abd", "mcp", "pip", "dip")}),
    Grasp("lateral", "key grip: fingers curled, thumb pad pressing on the side of the index",
          "seed 003 (lateral grasp)",
          {**_same({"mcp": 1.3, "pip": 1.4, "dip": 1.0}),
           "thumb": {"abd": 0.2, "mcp": 0.7, "pip": 0.6, "dip": 0.5}},
          {"thumb": ("mcp", "pip", "dip"), "index": ("mcp", "pip", "dip")}),
)}


class GraspError(ValueError):
    """A grasp that does not exist, or a grip the tendons cannot give."""


@dataclass(frozen=True)
class Setpoint:
    """One trajectory point: positions rad and feed-forward efforts N·m, in joint order."""

    joint_names: list[str]
    positions: np.ndarray
    efforts: np.ndarray | None  # None: no feed-forward (the message's effort stays empty)
    tensions: np.ndarray | None = None  # N per tendon that gives `efforts`, for reports


def grasp_names() -> list[str]:
    return list(GRASPS)


def get_grasp(name: str) -> Grasp:
    try:
        return GRASPS[name]
    except KeyError:
        raise GraspError(f"unknown grasp '{name}'; choose one of: "
                         f"{', '.join(GRASPS)}") from None


def posture(hand: HandModel, grasp: Grasp) -> np.ndarray:
    """The grasp's joint angles in the hand's order, clamped into the hand's limits.

    On the pupin preset nothing is clamped (tested); other presets may have narrower
    limits, and a setpoint must never pass a limit.
    """
    q = np.array([grasp.position(n) for n in hand.joint_names], dtype=float)
    return np.clip(q, hand.joint_limits[:, 0], hand.joint_limits[:, 1])


def _unit_squeeze(hand: HandModel, grasp: Grasp, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(joint torques of 1 N on each squeezing tendon, that 0/1 tendon mask)."""
    f = np.zeros(hand.n_tendons)
    for t, name in enumerate(hand.tendon_names):
        finger, _, rest = name.partition("_")
        if rest.removesuffix("_tendon") in grasp.squeeze.get(finger, ()):
            f[t] = 1.0
    return hand.P(q) @ f, f


def grip_efforts(hand: HandModel, grasp: Grasp, q: np.ndarray,
                 grip: float) -> tuple[np.ndarray, np.ndarray]:
    """(joint torques N·m, tendon tensions N) of a squeeze whose largest torque is `grip`."""
    if not np.isfinite(grip) or grip < 0:
        raise GraspError(f"grip must be a finite torque >= 0 N·m, got {grip}")
    tau_unit, f = _unit_squeeze(hand, grasp, q)
    peak = float(np.max(np.abs(tau_unit), initial=0.0))
    if grip == 0 or peak == 0:
        if grip > 0:
            raise GraspError(f"grasp '{grasp.name}' squeezes nothing: leave out the grip")
        return np.zeros(hand.n_joints), np.zeros(hand.n_tendons)
    limit = float(hand.rated_tension)  # the one tendon limit (hand_description)
    tension = grip / peak
    if tension > limit * (1 + 1e-9):  # max_grip() itself must pass despite round-off
        raise GraspError(
            f"grip {grip:g} N·m needs {tension:.1f} N per tendon, above the "
            f"{limit:g} N tendon limit: grasp '{grasp.name}' squeezes at most "
            f"{peak * limit:.3f} N·m")
    tension = min(tension, limit)
    tau = tau_unit * tension
    tau[np.abs(tau) < 1e-12] = 0.0  # round-off where no tendon reaches (the wrist)
    return tau, f * tension


def max_grip(hand: HandModel, name: str) -> float:
    """The largest grip (N·m) grasp `name` accepts: its peak torque at the tendon limit."""
    grasp = get_grasp(name)
    tau_unit, _ = _unit_squeeze(hand, grasp, posture(hand, grasp))
    return float(np.max(np.abs(tau_unit), initial=0.0)) * float(hand.rated_tension)


def grasp_setpoint(hand: HandModel, name: str, grip: float | None = None) -> Setpoint:
    """The named grasp as a setpoint; with `grip` (N·m), feed-forward efforts too."""
    grasp = get_grasp(name)
    q = posture(hand, grasp)
    if grip is None:
        return Setpoint(list(hand.joint_names), q, None)
    efforts, tensions = grip_efforts(hand, grasp, q, grip)
    return Setpoint(list(hand.joint_names), q, efforts, tensions)
