"""Capstan friction, seed 003 eq. (4): F' = F e^(-mu alpha)."""

import numpy as np
import pytest

from hand_description import load_hand
from hand_sim.capstan import CapstanFriction
from hand_sim.simulation import HandSimulation


@pytest.fixture(scope="module")
def hand():
    return load_hand("pupin")


def test_linearised_wrap_angles_match_the_exact_ones(hand):
    capstan = CapstanFriction(hand, np.zeros(hand.n_tendons))
    rng = np.random.default_rng(2)
    for _ in range(5):
        q = rng.uniform(hand.joint_limits[:, 0], hand.joint_limits[:, 1]) * 0.6
        np.testing.assert_allclose(capstan.wrap_angles(q), hand.alpha(q), atol=0.05)


def test_friction_is_the_tension_lost_over_the_wrap(hand):
    capstan = CapstanFriction(hand, np.full(hand.n_tendons, 0.2))
    q = np.zeros(hand.n_joints)
    tension = np.linspace(0, 40, hand.n_tendons)
    out_tension = tension * np.exp(-hand.pulley_friction * hand.alpha(q))  # eq. (4)
    np.testing.assert_allclose(capstan.frictionloss(tension, q) - 0.2, tension - out_tension,
                               rtol=1e-6, atol=1e-9)


def test_simulation_applies_it_to_taut_tendons_only(hand):
    sim = HandSimulation(hand)
    base = sim.capstan.base.copy()
    sim.set_targets(np.array([hand.servo_names.index("index_mcp_servo")]), np.array([1.5]))
    sim.step(600)
    loss = sim.model.tendon_frictionloss[sim.tendon_ids]
    tension = sim.tendon_tensions()
    i = hand.tendon_names.index("index_mcp_tendon")
    assert tension[i] > 5 and loss[i] > base[i]
    # set from the state at most 10 ms ago, when the finger had come to rest
    expected = sim.capstan.frictionloss(tension, sim.joint_positions())
    np.testing.assert_allclose(loss, expected, rtol=0.02)
    slack = tension == 0
    np.testing.assert_array_equal(loss[slack], base[slack])
