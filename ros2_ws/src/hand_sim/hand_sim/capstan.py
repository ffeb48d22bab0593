"""Capstan friction where each cable slides, seed 003_9124894946db046b eq. (4).

A cable of tension T sliding over a guide or joint it wraps by alpha leaves it with
T e^(-mu alpha) (mu = 0.14, seed 003): the tension drops by up to
T_high (1 - e^(-mu alpha)) across the crossing, T_high being the larger of the two sides,
against the direction the cable slides. Where it is anchored it does not slide and there
is no such loss; the series spring's stretch is not sliding either.

How it is put into MuJoCo: for every crossing (``hand_description.routing``: each run of
path points on one body between the drum end and the anchor's body) a *sliding tendon*
is added to the model over the sub-path from that crossing to the anchor. Its length
changes exactly as fast as the cable slides past the crossing, so its MuJoCo
``frictionloss`` (a dry-friction constraint with stiction) acts on that sliding and on
nothing else; its generalized force is the tension drop F_k times d(sub-path)/dq, which is
what a cable with tension T_k = T_(k-1) - F_k in each segment exerts (virtual work). The
sliding tendons carry no spring and no mass. Their friction limit is set from the tension
on each side: T_0 is the spring's tension at the drum, T_k = T_(k-1) - F_k with F_k the
friction force MuJoCo applied last (``efc_force``), limit_k = max(T_(k-1), T_k) *
(1 - e^(-mu alpha_k)) with alpha_k the crossing's wrap now. Updated every few steps; the
fixed point of that update is eq. (4) in both directions (pulling in: T_k = T_(k-1)
e^(-mu alpha); paying out: T_k = T_(k-1) e^(mu alpha)).
"""

from __future__ import annotations

from typing import Sequence

import mujoco
import numpy as np

from hand_description.routing import Crossing, CrossingWraps, tendon_crossings

SLIDE_TAG = "@slide@"  # sliding tendon names: "<tendon>@slide@<body>"


def sliding_tendon_name(crossing: Crossing) -> str:
    return f"{crossing.tendon_name}{SLIDE_TAG}{crossing.body}"


def add_sliding_tendons(spec: mujoco.MjSpec, crossings: Sequence[Crossing]) -> None:
    """Add one massless, springless, invisible spatial tendon per crossing to ``spec``."""
    for c in crossings:
        tendon = spec.add_tendon(name=sliding_tendon_name(c))
        tendon.width = 0.0002
        tendon.rgba = [0.0, 0.0, 0.0, 0.0]
        tendon.group = 5
        tendon.frictionloss = 0.0  # set at run time from the tension
        for hop in c.sub_path:
            if hop[0] == "site":
                tendon.wrap_site(hop[1])
            else:
                tendon.wrap_geom(hop[1], hop[2])


def crossings_of(model: mujoco.MjModel, tendon_ids: Sequence[int]) -> list[Crossing]:
    """The crossings of the given (cable) tendons of a compiled model."""
    return tendon_crossings(model, list(tendon_ids))


class CapstanFriction:
    """Sets the friction limit of each sliding tendon from tension and wrap (eq. (4)).

    ``model`` must contain the sliding tendons (``add_sliding_tendons``) of ``crossings``;
    ``cable_ids`` are the model ids of the cables, in the order of ``tension`` passed to
    ``update``.
    """

    def __init__(self, model: mujoco.MjModel, crossings: Sequence[Crossing],
                 cable_ids: Sequence[int], mu: float) -> None:
        self.model = model
        self.mu = float(mu)  # seed 003: 0.14
        self.crossings = list(crossings)
        self.names = [sliding_tendon_name(c) for c in self.crossings]
        self.slide_ids = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, n)
                                   for n in self.names], dtype=int)
        if np.any(self.slide_ids < 0):
            raise ValueError("model lacks the sliding tendons: call add_sliding_tendons first")
        # the same crossings read from this model (ids and wrap addresses as compiled)
        names = {c.name for c in self.crossings}
        here = [c for c in tendon_crossings(model, [int(i) for i in cable_ids]) if c.name in names]
        if [c.name for c in here] != [c.name for c in self.crossings]:
            raise ValueError("the crossings do not match this model's cables")
        self.crossings = here
        by_id = {int(t): k for k, t in enumerate(cable_ids)}
        self.cable_index = np.array([by_id[c.tendon] for c in here], dtype=int)
        self.wraps = CrossingWraps(model, here)
        first = np.ones(len(self.crossings), dtype=bool)
        first[1:] = self.cable_index[1:] != self.cable_index[:-1]
        self._group_start = np.maximum.accumulate(np.where(first, np.arange(len(first)), 0))
        self.limits = np.zeros(len(self.crossings))
        self.tension_after = np.zeros(len(self.crossings))  # far side of each crossing, N
        self.alpha = np.zeros(len(self.crossings))

    def friction_forces(self, data: mujoco.MjData) -> np.ndarray:
        """Signed friction force MuJoCo applied on each sliding tendon last step, N."""
        nefc = data.nefc
        out = np.zeros(len(self.crossings))
        if nefc == 0:
            return out
        rows = np.flatnonzero(data.efc_type[:nefc] == int(mujoco.mjtConstraint.mjCNSTR_FRICTION_TENDON))
        if rows.size == 0:
            return out
        full = np.zeros(self.model.ntendon)
        full[data.efc_id[rows]] = data.efc_force[rows]
        return full[self.slide_ids]

    def update(self, data: mujoco.MjData, tension: np.ndarray) -> np.ndarray:
        """Set each sliding tendon's frictionloss from the cables' tensions; returns it."""
        if not self.crossings:
            return self.limits
        f = self.friction_forces(data)
        t0 = np.maximum(np.asarray(tension, dtype=float)[self.cable_index], 0.0)
        cum = np.cumsum(f)
        before_sum = cum - f - (cum[self._group_start] - f[self._group_start])
        t_before = np.maximum(t0 - before_sum, 0.0)
        t_after = np.maximum(t_before - f, 0.0)
        self.alpha = self.wraps(data)
        self.limits = np.maximum(t_before, t_after) * (1.0 - np.exp(-self.mu * self.alpha))
        self.tension_after = t_after
        self.model.tendon_frictionloss[self.slide_ids] = self.limits
        return self.limits

