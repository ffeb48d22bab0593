"""Which joints and tendons make one allocation problem (seed 003_9124894946db046b eq. (2),
solved per finger by `allocation.TendonAllocator`).

The coupling P(q) of a tendon hand is block-diagonal by finger: a finger's tendons move
its own joints only. The presets name every joint and tendon `<finger>_...`, and a model
written that way is grouped by name. A tendon that no finger's name claims (tendon
"flexor" of finger "finger") joins the joints it moves, those where P is not zero at the
rest posture or mid-range; groups that share a joint are one problem.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from hand_control.allocation import FingerProblem
from hand_description import HandModel

MAX_TENDONS = 8  # per problem: every pattern of active bounds is solved, 3^8 = 6561
MOVES = 1e-6  # m: a moment arm under a micron moves nothing


def _moved_joints(hand: HandModel) -> np.ndarray:
    """(n_joints, n_tendons) bool: the tendon moves the joint (P != 0) at rest or mid-range."""
    lo, hi = hand.joint_limits.T
    mid = np.where(np.isfinite(lo) & np.isfinite(hi), (lo + hi) / 2.0, 0.0)
    rest = np.clip(np.zeros(hand.n_joints), lo, hi)
    return (np.abs(hand.P(rest)) > MOVES) | (np.abs(hand.P(mid)) > MOVES)


def finger_problems(hand: HandModel, tendons: Sequence[int],
                    skip_joints: Sequence[int] = ()) -> list[FingerProblem]:
    """The allocation problems over the tendons given (those an actuator pulls), leaving
    out `skip_joints` (turned by their own actuators). ValueError if one problem would
    hold more than MAX_TENDONS tendons."""
    skip = {int(j) for j in skip_joints}
    groups: list[tuple[set[int], set[int]]] = []
    for finger in hand.finger_names:
        joints = {i for i, n in enumerate(hand.joint_names)
                  if n.startswith(finger + "_") and i not in skip}
        own = {int(t) for t in tendons if hand.tendon_names[t].startswith(finger + "_")}
        if own:
            groups.append((joints, own))
    claimed = set().union(*(g[1] for g in groups)) if groups else set()
    leftover = [int(t) for t in tendons if int(t) not in claimed]
    moved = _moved_joints(hand) if leftover else None
    for t in leftover:
        joints, own = set(map(int, np.flatnonzero(moved[:, t]))) - skip, {t}
        kept = []
        for g in groups:
            if g[0] & joints:
                joints, own = joints | g[0], own | g[1]
            else:
                kept.append(g)
        groups = kept + [(joints, own)]
    for joints, own in groups:
        if len(own) > MAX_TENDONS:
            names = ", ".join(hand.tendon_names[t] for t in sorted(own))
            raise ValueError(f"tendons {names} act on one chain of joints: the controller "
                             f"allocates at most {MAX_TENDONS} tendons together")
    return [FingerProblem(sorted(j), sorted(t)) for j, t in groups]
