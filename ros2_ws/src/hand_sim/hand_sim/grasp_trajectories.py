"""The demonstrator's grasps as smooth joint trajectories of the human22 hand.

A grasp is a rest posture, a preshape, a closed posture and the object it closes on. The
trajectory goes rest -> preshape -> closed -> hold (-> release -> rest, when looping),
each segment a minimum-jerk profile (T. Flash and N. Hogan, "The coordination of arm
movements", J. Neuroscience 5, 1985: the smooth, bell-shaped velocity of human reaching),
the fingers a few tens of ms apart (people do not close all fingers in lock step).
Closed postures are where each finger first touches the object (`close_on_object`), so
fingers rest on its surface instead of passing through it. Joint limits are the human
hand model's (seed 000_7fedc087662c98aa, via hand_description's human22 preset); every
posture is checked against them.

Grasps (names are the `grasp` parameter, the same names as `hand grasp`):
  cylindrical, top, lateral   seed 003_9124894946db046b (the grasps captured with Kinect)
  power, precision            seed 004_e10886e0809e0078 (prehensile (power) / precision
                              grasp of a sphere of radius 2.75 cm; precision: proximal
                              joints only); `prehensile` is an alias of `power`
  pinch                       seed 000_7fedc087662c98aa (fingertip grasp of a 1 g object)
  open                        the empty hand opened flat and held open
  open_close                  open/close cycles of the empty hand
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hand_sim.demonstrator_scene import HeldObject

# seed 004_e10886e0809e0078: the contact object is a sphere of radius 2.75 cm.
SPHERE_RADIUS = 0.0275
_Q90X = (0.7071068, 0.7071068, 0.0, 0.0)  # object z axis along the palm's y (across)

FINGERS = ("thumb", "index", "middle", "ring", "little")
# A held sphere's position given as this: midway between the thumb and index pads of the
# closed target posture, sized to touch both (a pinch closes on it whatever the hand).
BETWEEN_THUMB_AND_INDEX = (np.nan, np.nan, np.nan)
# Finger onset lags, s (at speed 1): index leads, the ulnar fingers follow (chosen).
FINGER_LAG = {"thumb": 0.02, "index": 0.0, "middle": 0.03, "ring": 0.06, "little": 0.09}


def posture(joint_names: list[str], thumb=(0.0, 0.0, 0.0), index=(0.0, 0.0, 0.0, 0.0),
            middle=(0.0, 0.0, 0.0, 0.0), ring=(0.0, 0.0, 0.0, 0.0),
            little=(0.0, 0.0, 0.0, 0.0), wrist=(0.0, 0.0, 0.0)) -> np.ndarray:
    """A posture in joint_names order from per-finger tuples (abd, mcp, [pip,] dip|ip) and
    the wrist (forearm_roll, wrist_yaw, wrist_pitch), rad."""
    values = {}
    for finger, joints, v in [("thumb", ("abd", "mcp", "ip"), thumb),
                              ("index", ("abd", "mcp", "pip", "dip"), index),
                              ("middle", ("abd", "mcp", "pip", "dip"), middle),
                              ("ring", ("abd", "mcp", "pip", "dip"), ring),
                              ("little", ("abd", "mcp", "pip", "dip"), little)]:
        values.update({f"{finger}_{j}": x for j, x in zip(joints, v)})
    values.update(zip(("forearm_roll", "wrist_yaw", "wrist_pitch"), wrist))
    unknown = set(values) - set(joint_names)
    if unknown:
        raise ValueError(f"posture names joints the hand lacks: {sorted(unknown)}")
    return np.array([values.get(n, 0.0) for n in joint_names])


@dataclass(frozen=True)
class Grasp:
    name: str
    source: str
    held: HeldObject | None
    preshape: dict
    closed: dict
    contact_fingers: tuple[str, ...] = FINGERS  # fingers that stop on the object (all that
    # would pass through it: a finger never goes through the object)
    rest: dict | None = None  # this grasp's rest posture (None: REST)


# Rest: the relaxed human hand is slightly flexed (chosen).
REST = dict(thumb=(0.3, 0.1, 0.1), index=(0.05, 0.15, 0.2, 0.1), middle=(0.0, 0.15, 0.2, 0.1),
            ring=(0.0, 0.2, 0.25, 0.1), little=(0.05, 0.25, 0.3, 0.15), wrist=(0.0, 0.0, 0.1))

GRASPS: dict[str, Grasp] = {g.name: g for g in [
    Grasp("cylindrical", "seed 003: cylindrical grasp (a 6 cm bottle across the palm)",
          HeldObject("bottle", "cylinder", (0.03, 0.09), (0.075, 0.0, 0.0125 + 0.038), _Q90X,
                     (0.20, 0.45, 0.30, 1.0)),
          preshape=dict(thumb=(1.0, 0.0, 0.0), index=(0.05, 0.3, 0.2, 0.1),
                        middle=(0.0, 0.3, 0.2, 0.1), ring=(0.0, 0.3, 0.2, 0.1),
                        little=(0.05, 0.3, 0.2, 0.1), wrist=(0.0, 0.0, 0.15)),
          closed=dict(thumb=(1.0, 1.0, 1.3), index=(0.0, 1.5, 1.9, 1.5),
                      middle=(0.0, 1.5, 1.9, 1.5), ring=(0.0, 1.5, 1.9, 1.5),
                      little=(0.0, 1.5, 1.9, 1.5), wrist=(0.0, 0.0, 0.2)),
          # the bottle lies across the thumb's path: the relaxed thumb starts in the palm
          # plane (REST's slight opposition would already touch it), swings out into
          # opposition round the bottle's end in the preshape, then wraps onto it
          rest=dict(REST, thumb=(0.05, 0.0, 0.0)),
          ),
    Grasp("top", "seed 003: grasp from the top (fingertips round a 6 cm lid)",
          HeldObject("lid", "cylinder", (0.03, 0.012), (0.09, -0.005, 0.06),
                     (1.0, 0.0, 0.0, 0.0), (0.75, 0.70, 0.20, 1.0)),
          preshape=dict(thumb=(1.0, 0.1, 0.0), index=(0.2, 0.3, 0.1, 0.0),
                        middle=(0.05, 0.3, 0.1, 0.0), ring=(0.15, 0.3, 0.1, 0.0),
                        little=(0.25, 0.3, 0.1, 0.0), wrist=(0.0, 0.0, 0.0)),
          closed=dict(thumb=(1.0, 1.0, 0.8), index=(0.2, 1.5, 0.9, 0.4),
                      middle=(0.05, 1.5, 0.9, 0.4), ring=(0.15, 1.5, 0.9, 0.4),
                      little=(0.25, 1.5, 0.9, 0.4), wrist=(0.0, 0.0, -0.1))),
    Grasp("lateral", "seed 003: lateral grasp (a card pressed by the thumb onto the "
          "curled index)",
          HeldObject("card", "box", (0.026, 0.018, 0.002), (0.082, -0.032, 0.060),
                     (1.0, 0.0, 0.0, 0.0), (0.85, 0.85, 0.90, 1.0)),
          preshape=dict(thumb=(0.15, 0.1, 0.0), index=(0.0, 0.5, 0.7, 0.4),
                        middle=(0.0, 0.9, 1.2, 0.6), ring=(0.0, 1.0, 1.3, 0.7),
                        little=(0.0, 1.1, 1.4, 0.7), wrist=(0.0, 0.0, 0.1)),
          closed=dict(thumb=(0.3, 1.0, 0.9), index=(0.0, 1.1, 1.5, 0.9),
                      middle=(0.0, 1.3, 1.7, 1.0), ring=(0.0, 1.4, 1.8, 1.0),
                      little=(0.0, 1.5, 1.8, 1.0), wrist=(0.0, 0.0, 0.1))),
    Grasp("power", "seed 004: prehensile (power) grasp of a 2.75 cm sphere",
          HeldObject("sphere", "sphere", (SPHERE_RADIUS,), (0.085, 0.0, 0.0125 + 0.031),
                     rgba=(0.85, 0.35, 0.20, 1.0)),
          preshape=dict(thumb=(0.9, 0.2, 0.1), index=(0.1, 0.3, 0.3, 0.1),
                        middle=(0.0, 0.3, 0.3, 0.1), ring=(0.1, 0.3, 0.3, 0.1),
                        little=(0.15, 0.3, 0.3, 0.1), wrist=(0.0, 0.0, 0.1)),
          closed=dict(thumb=(1.0, 1.0, 1.3), index=(0.1, 1.5, 1.9, 1.5),
                      middle=(0.0, 1.5, 1.9, 1.5), ring=(0.1, 1.5, 1.9, 1.5),
                      little=(0.15, 1.5, 1.9, 1.5), wrist=(0.0, 0.0, 0.15))),
    # seed 004: "only the proximal phalanges were actuated, and the object was located
    # closer to the distal phalanges": the MCP joints close, PIP/DIP stay nearly straight.
    Grasp("precision", "seed 004: precision grasp of a 2.75 cm sphere (MCP only)",
          HeldObject("sphere", "sphere", (SPHERE_RADIUS,), (0.078, -0.012, 0.080),
                     rgba=(0.85, 0.35, 0.20, 1.0)),
          preshape=dict(thumb=(1.0, 0.2, 0.1), index=(0.1, 0.2, 0.1, 0.05),
                        middle=(0.0, 0.2, 0.1, 0.05), ring=(0.1, 0.2, 0.1, 0.05),
                        little=(0.15, 0.2, 0.1, 0.05), wrist=(0.0, 0.0, 0.0)),
          closed=dict(thumb=(1.0, 1.0, 0.4), index=(0.1, 1.5, 0.15, 0.1),
                      middle=(0.0, 1.5, 0.15, 0.1), ring=(0.1, 1.5, 0.15, 0.1),
                      little=(0.15, 1.5, 0.15, 0.1), wrist=(0.0, 0.0, 0.0))),
    Grasp("pinch", "seed 000: fingertip grasp of a light object (a 1 g bead)",
          HeldObject("bead", "sphere", (0.008,), BETWEEN_THUMB_AND_INDEX,
                     rgba=(0.95, 0.95, 0.95, 1.0)),
          preshape=dict(thumb=(0.9, 0.2, 0.1), index=(0.0, 0.3, 0.3, 0.1),
                        middle=(0.0, 0.3, 0.35, 0.15), ring=(0.0, 0.35, 0.4, 0.2),
                        little=(0.0, 0.4, 0.45, 0.2), wrist=(0.0, 0.0, 0.1)),
          closed=dict(thumb=(1.05, 1.0, 0.6), index=(-0.1, 1.2, 1.0, 0.4),
                      middle=(0.0, 0.5, 0.6, 0.3), ring=(0.0, 0.6, 0.7, 0.35),
                      little=(0.0, 0.7, 0.8, 0.4), wrist=(0.0, 0.0, 0.1))),
    Grasp("open", "the empty hand opened flat and held open", None,
          preshape=dict(thumb=(0.15, 0.0, 0.0), index=(0.05, 0.0, 0.0, 0.0),
                        middle=(0.0, 0.0, 0.0, 0.0), ring=(0.05, 0.0, 0.0, 0.0),
                        little=(0.1, 0.0, 0.0, 0.0), wrist=(0.0, 0.0, 0.0)),
          closed=dict(), contact_fingers=()),
    Grasp("open_close", "open/close cycles: fist and open hand", None,
          preshape=dict(thumb=(0.4, 0.0, 0.0), index=(0.15, 0.0, 0.0, 0.0),
                        middle=(0.0, 0.0, 0.0, 0.0), ring=(0.1, 0.0, 0.0, 0.0),
                        little=(0.2, 0.0, 0.0, 0.0), wrist=(0.0, 0.0, 0.0)),
          closed=dict(thumb=(0.7, 0.9, 1.0), index=(0.0, 1.4, 1.7, 1.1),
                      middle=(0.0, 1.4, 1.7, 1.1), ring=(0.0, 1.4, 1.7, 1.1),
                      little=(0.0, 1.4, 1.7, 1.1), wrist=(0.0, 0.0, -0.1)),
          contact_fingers=()),
]}

# Old names still accepted (the `grasp` parameter and `hand-demonstrator --grasp`).
ALIASES = {"prehensile": "power"}


def grasp_by_name(name: str) -> Grasp:
    """The grasp called `name` (a `hand grasp` name, or an alias); ValueError if none."""
    grasp = GRASPS.get(ALIASES.get(name, name))
    if grasp is None:
        raise ValueError(f"grasp must be one of {', '.join(GRASPS)} (or the alias "
                         f"{', '.join(ALIASES)}), got '{name}'")
    return grasp


# Segment durations at speed 1, s (chosen: a calm human grasp takes about a second).
PHASES = (("rest", 0.6), ("preshape", 0.8), ("closed", 1.0), ("hold", 1.2),
          ("release", 0.8), ("rest_again", 0.6))


def _min_jerk(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position and d/ds of the minimum-jerk profile 10 s^3 - 15 s^4 + 6 s^5 on [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2), 30 * s**2 * (1 - s) ** 2


class GraspTrajectory:
    """q(t), q'(t) of one grasp: rest, preshape, closed, hold, then (loop) release, rest."""

    def __init__(self, joint_names: list[str], limits: np.ndarray, rest: np.ndarray,
                 preshape: np.ndarray, closed: np.ndarray, speed: float = 1.0,
                 loop: bool = True) -> None:
        if not speed > 0:
            raise ValueError(f"speed must be > 0, got {speed}")
        self.joint_names = list(joint_names)
        self.limits = np.asarray(limits, dtype=float)
        for label, q in (("rest", rest), ("preshape", preshape), ("closed", closed)):
            bad = [n for n, v, (lo, hi) in zip(joint_names, q, self.limits)
                   if not lo - 1e-9 <= v <= hi + 1e-9]
            if bad:
                raise ValueError(f"{label} posture outside the joint limits: {', '.join(bad)}")
        self.speed = float(speed)
        self.loop = bool(loop)
        keys = [rest, rest, preshape, closed, closed, preshape, rest]
        phases = PHASES if loop else PHASES[:4]
        self._keys = np.array(keys[:len(phases) + 1])
        self._durations = np.array([d for _, d in phases]) / self.speed
        self._starts = np.concatenate([[0.0], np.cumsum(self._durations)])
        self.period = float(self._starts[-1])
        lag = np.zeros(len(joint_names))
        for i, name in enumerate(joint_names):
            finger = name.split("_", 1)[0]
            lag[i] = FINGER_LAG.get(finger, 0.0) / self.speed
        self._lag = lag

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions (rad) and velocities (rad/s) at time t (s)."""
        tj = np.full(len(self.joint_names), float(t)) - self._lag
        if self.loop:  # every finger starts at rest, then cycles
            tj = np.where(tj < 0, 0.0, np.mod(tj, self.period))
        tj = np.clip(tj, 0.0, self.period)
        seg = np.clip(np.searchsorted(self._starts, tj, side="right") - 1, 0,
                      len(self._durations) - 1)
        cols = np.arange(len(tj))
        a, b = self._keys[seg, cols], self._keys[seg + 1, cols]
        dur = self._durations[seg]
        shape, rate = _min_jerk((tj - self._starts[seg]) / dur)
        q = a + (b - a) * shape
        qd = (b - a) * rate / dur
        if not self.loop:
            qd = np.where(np.full_like(tj, float(t)) - self._lag >= self.period, 0.0, qd)
        return np.clip(q, self.limits[:, 0], self.limits[:, 1]), qd


# The calibration phase a capture session starts with (seed 003_9124894946db046b section 5
# measures the subject's segment lengths in a short calibration): the flat, open hand held
# still facing the camera for CALIBRATION_FLAT_SHARE of it, then the fingers move (each
# finger curls and opens in turn, the thumb swings and curls, the fingers spread), then the
# hand relaxes into the grasp's rest posture. Chosen: a capture node's default wants
# 15 still frames and 40 motion frames taken every other frame (~0.5 s + ~2.7 s at 30 Hz);
# the hold and the moves are several times that, so a loaded consumer that drops frames
# still sees enough of both.
CALIBRATION_FLAT_SHARE = 0.25
_CALIBRATION_MOVES = (
    *[(dict(**{f: (0.0, 0.9, 1.0, 0.6)}), {}) for f in ("index", "middle", "ring", "little")],
    (dict(thumb=(0.9, 0.0, 0.0)),), (dict(thumb=(0.9, 0.7, 0.9)),), (dict(thumb=(0.3, 0.6, 0.9)),),
    (dict(index=(0.2, 0.0, 0.0, 0.0), middle=(0.1, 0.0, 0.0, 0.0), ring=(0.15, 0.0, 0.0, 0.0),
          little=(0.2, 0.0, 0.0, 0.0)), {}),
)


class CalibrationTrajectory:
    """q(t), q'(t) of the calibration phase, t in [0, duration]: flat and still, finger
    motion, then a min-jerk move onto `end` (the grasp's first posture); zero (flat) before
    0, `end` after `duration`."""

    def __init__(self, joint_names: list[str], limits: np.ndarray, end: np.ndarray,
                 duration: float) -> None:
        if not duration > 0:
            raise ValueError(f"calibration duration must be > 0 s, got {duration}")
        limits = np.asarray(limits, dtype=float)
        flat = np.clip(np.zeros(len(joint_names)), limits[:, 0], limits[:, 1])
        keys = [flat, flat]
        for move in _CALIBRATION_MOVES:
            keys += [np.clip(posture(joint_names, **m), limits[:, 0], limits[:, 1])
                     for m in move]
        keys.append(np.asarray(end, dtype=float))
        self.flat = flat
        self.duration = float(duration)
        self.flat_s = CALIBRATION_FLAT_SHARE * self.duration
        step = (self.duration - self.flat_s) / (len(keys) - 2)
        self._keys = np.array(keys)
        self._starts = np.concatenate([[0.0], self.flat_s + step * np.arange(len(keys) - 1)])
        self._step = step

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        t = float(np.clip(t, 0.0, self.duration))
        seg = int(np.clip(np.searchsorted(self._starts, t, side="right") - 1, 0,
                          len(self._keys) - 2))
        dur = self.flat_s if seg == 0 else self._step
        a, b = self._keys[seg], self._keys[seg + 1]
        shape, rate = _min_jerk(np.array((t - self._starts[seg]) / dur))
        qd = (b - a) * rate / dur if t < self.duration else np.zeros_like(a)
        return a + (b - a) * shape, qd
