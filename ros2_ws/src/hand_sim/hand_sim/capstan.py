"""Capstan friction of the tendons over their pulleys, seed 003_9124894946db046b eq. (4).

A tendon of tension T wrapped by alpha over a pulley of friction coefficient mu leaves it
with T e^(-mu alpha): up to T (1 - e^(-mu alpha)) is lost to friction, in whichever
direction the tendon slides. MuJoCo models tendon friction as a dry friction of a set
maximum (frictionloss), so we set that maximum from the current tension.

Approximation (stated): alpha(q) is linearised once about the initial posture from
hand_description's exact wrap angles (alpha = alpha0 + A q, clipped at 0); the wrap of a
tendon over its pulleys changes linearly with the joints it crosses in our routing.
"""

from __future__ import annotations

import numpy as np

from hand_description import HandModel


class CapstanFriction:
    def __init__(self, hand: HandModel, base_frictionloss: np.ndarray, step: float = 1e-3) -> None:
        self.mu = hand.pulley_friction  # seed 003: mu = 0.14
        q0 = np.zeros(hand.n_joints)
        self.alpha0 = hand.alpha(q0)
        columns = []
        for j in range(hand.n_joints):
            dq = np.zeros(hand.n_joints)
            dq[j] = step
            columns.append((hand.alpha(q0 + dq) - hand.alpha(q0 - dq)) / (2 * step))
        self.A = np.array(columns).T  # (n_tendons, n_joints)
        self.base = np.asarray(base_frictionloss, dtype=float).copy()

    def wrap_angles(self, q: np.ndarray) -> np.ndarray:
        return np.maximum(self.alpha0 + self.A @ q, 0.0)

    def frictionloss(self, tension: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Maximum friction force per tendon, N: the model's constant part plus eq. (4)."""
        return self.base + tension * (1.0 - np.exp(-self.mu * self.wrap_angles(q)))
