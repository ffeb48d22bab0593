"""Tendon allocation: always within bounds, and the exact optimum (checked against
scipy.optimize.lsq_linear, an independent bounded least-squares solver)."""

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from hand_control.allocation import REGULARISATION, FingerProblem, TendonAllocator
from hand_control.controller import TendonController
from hand_description import load_hand

HAND = load_hand("pupin")
CTL = TendonController(HAND)
ALLOC = CTL.allocator
RNG = np.random.default_rng(7)


def random_posture():
    lo, hi = HAND.joint_limits.T
    return lo + RNG.random(HAND.n_joints) * (hi - lo)


def scipy_reference(P, tau, finger):
    """The same objective, stacked as one least-squares system, solved by scipy's BVLS."""
    A = P[np.ix_(finger.joints, finger.tendons)]
    n = len(finger.tendons)
    scale = np.trace(A.T @ A) / n
    weight = ALLOC.weight[finger.tendons]
    stacked = np.vstack([A, np.diag(np.sqrt(REGULARISATION * scale * weight))])
    rhs = np.concatenate([tau[finger.joints], np.zeros(n)])
    lo, hi = ALLOC.f_min[finger.tendons], ALLOC.f_max[finger.tendons]
    return lsq_linear(stacked, rhs, bounds=(lo, hi), method="bvls", tol=1e-14).x


@pytest.mark.parametrize("scale", [0.01, 0.1, 1.0])
def test_matches_scipy_bounded_least_squares(scale):
    fingers = [g for g in ALLOC.groups][0]
    for _ in range(40):
        q = random_posture()
        P = HAND.P(q)
        tau = RNG.normal(0.0, scale, HAND.n_joints)  # often infeasible: negative, beyond f_max
        out = ALLOC.solve(P, tau)
        for k in range(len(fingers.joints)):
            finger = FingerProblem(fingers.joints[k], fingers.tendons[k])
            ref = scipy_reference(P, tau, finger)
            np.testing.assert_allclose(out.tensions[finger.tendons], ref, atol=1e-6 * (1 + scale * 100))


def test_feasible_targets_are_met_exactly():
    for _ in range(30):
        q = random_posture()
        P = HAND.P(q)
        f_true = 1.0 + RNG.random(HAND.n_tendons) * 40.0
        out = ALLOC.solve(P, P @ f_true)
        np.testing.assert_allclose(out.tensions, f_true, atol=1e-3)  # eq. (15) term: < 1 mN
        assert np.nanmax(np.abs(out.residual)) < 1e-5


@pytest.mark.parametrize("tau", [
    np.full(23, np.nan), np.full(23, np.inf), np.full(23, -np.inf), np.full(23, 1e9),
    np.full(23, -1e9), np.r_[np.full(10, np.nan), np.full(13, 5.0)], np.zeros(23)])
def test_adversarial_torques_stay_in_bounds_and_report_residual(tau):
    P = HAND.P(random_posture())
    out = ALLOC.solve(P, tau)
    assert np.all(out.tensions >= ALLOC.f_min) and np.all(out.tensions <= ALLOC.f_max)
    assert np.all(out.tensions >= 0) and np.all(out.tensions <= HAND.rated_tension)
    finite = np.isfinite(tau) & ALLOC.driven
    assert np.all(np.isfinite(out.residual[finite]))
    if np.all(np.abs(tau[finite]) >= 1e9):
        assert np.all(np.abs(out.residual[finite]) > 1e8)  # infeasible: reported, not hidden


def test_rejects_inverted_bounds():
    with pytest.raises(ValueError):
        TendonAllocator([], 1, 1, 5.0, 1.0)


def test_a_max_tension_above_the_rated_tension_is_held_to_it():
    # one tendon limit (hand_description's rated tension): a controller configured
    # higher still never asks a tendon for more
    ctl = TendonController(HAND, max_tension=10 * HAND.rated_tension)
    P = HAND.P(random_posture())
    out = ctl.allocator.solve(P, np.full(23, 1e9))
    assert np.all(ctl.allocator.f_max == HAND.rated_tension)
    assert out.tensions.max() <= HAND.rated_tension
