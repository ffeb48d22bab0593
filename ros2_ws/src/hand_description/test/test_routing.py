"""Tendon routing invariants over the whole joint range (not at one posture).

A flexor is a cable on the palm side of every flexion joint it crosses: pulling it can only
flex them. So over a grid of postures within the joint limits, MuJoCo's moment-arm matrix
P(q) (-dL/dq of the real spatial tendons) must have, for every tendon and every flexion
joint between the palm and the tendon's anchor, the flexing sign, a lever of at least half
that joint's pulley radius (a cable drawn into the axis would need unbounded tension) and
no more than the finger's own radius there (a cable further out would stand off the skin).
"""

import itertools

import numpy as np
import pytest

from hand_description import load_hand

GRID = 5  # postures per joint: 5^4 = 625 per finger, the limits included


@pytest.fixture(scope="module")
def pupin():
    return load_hand("pupin")


def _finger_grid(hand, finger):
    names = [j.name for j in finger.joints]
    idx = [hand.joint_names.index(n) for n in names]
    lo, hi = hand.joint_limits[idx].T
    for combo in itertools.product(*[np.linspace(a, b, GRID) for a, b in zip(lo, hi)]):
        q = np.zeros(hand.n_joints)
        q[idx] = combo
        yield q


def _worst(hand, finger):
    """Per (tendon, joint) of this finger: the smallest and largest P over the grid, and
    where the smallest was."""
    tendons = [hand.tendon_names.index(f"{j.name}_tendon") for j in finger.joints]
    joints = [hand.joint_names.index(j.name) for j in finger.joints]
    lo = np.full((len(joints), len(tendons)), np.inf)
    hi = np.full_like(lo, -np.inf)
    where = np.zeros(lo.shape + (hand.n_joints,))
    others = 0.0
    for q in _finger_grid(hand, finger):
        P = hand.P(q)
        sub = P[np.ix_(joints, tendons)]
        low = sub < lo
        where[low] = q
        lo, hi = np.minimum(lo, sub), np.maximum(hi, sub)
        rest = np.delete(P[:, tendons], joints, axis=0)  # other fingers and the wrist
        others = max(others, float(np.abs(rest).max()))
    return lo, hi, where, others


def _crossed(finger, t):
    """Flexion joints (indices into finger.joints) tendon t flexes or passes: its own
    and every flexion joint nearer the palm."""
    return [j for j in range(t + 1) if finger.joints[j].kind == "flex"]


@pytest.mark.parametrize("name", ["thumb", "index", "middle", "ring", "little"])
def test_every_flexor_flexes_every_joint_it_crosses_over_the_whole_range(pupin, name):
    finger = next(f for f in pupin.parameters.fingers if f.name == name)
    lo, hi, where, others = _worst(pupin, finger)
    for t, own in enumerate(finger.joints):
        for j in _crossed(finger, t):
            jt = finger.joints[j]
            radius = finger.radii[jt.link]
            q = np.round(where[j, t][[pupin.joint_names.index(x.name) for x in finger.joints]], 2)
            assert lo[j, t] >= 0.5 * jt.pulley_radius, (
                f"{own.name}_tendon about {jt.name}: moment arm {lo[j, t] * 1e3:.2f} mm "
                f"at q = {q} (must flex it, >= {0.5e3 * jt.pulley_radius:.2f} mm)")
            assert hi[j, t] <= radius, (
                f"{own.name}_tendon about {jt.name}: {hi[j, t] * 1e3:.2f} mm, off the finger")
        # joints beyond its anchor: untouched
        for j in range(t + 1, len(finger.joints)):
            assert lo[j, t] == pytest.approx(0.0, abs=1e-9)
            assert hi[j, t] == pytest.approx(0.0, abs=1e-9)
    assert others < 1e-9  # no other finger, no wrist joint


@pytest.mark.parametrize("name", ["thumb", "index", "middle", "ring", "little"])
def test_flexors_never_push_the_finger_out_sideways(pupin, name):
    """Tendons that cross the abduction joint to reach the flexion joints pull the finger
    back toward its abduction rest (q_abd = 0, the lower limit) if at all, never further
    out, and only a little next to the abduction tendon's own pulley."""
    finger = next(f for f in pupin.parameters.fingers if f.name == name)
    abd = next(j for j in finger.joints if j.kind == "abd")
    a = pupin.joint_names.index(abd.name)
    flexors = [pupin.tendon_names.index(f"{j.name}_tendon") for j in finger.joints
               if j.kind == "flex"]
    for q in _finger_grid(pupin, finger):
        arm = pupin.P(q)[a, flexors]
        assert np.all(arm * np.sign(q[a]) <= 1e-7), (q[a], arm)
        assert np.all(np.abs(arm) <= abd.pulley_radius)
