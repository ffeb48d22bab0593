"""Capstan friction where each cable slides, seed 003_9124894946db046b eq. (4).

A cable of tension T sliding over a guide or joint it wraps by alpha leaves it with
T e^(-mu alpha) (mu = 0.14, seed 003): the tension drops by up to
T_high (1 - e^(-mu alpha)) across the crossing, T_high being the larger of the two sides,
against the direction the cable slides. Where it is anchored it does not slide and there
is no such loss; the series spring's stretch is not sliding either.

How it is put into MuJoCo: for every crossing (``hand_description.routing``: each run of
path points on one body between the drum end and the anchor's body) a *sliding tendon*
is added to the model. The cable slides past a crossing as fast as the path length from
the crossing to the anchor changes; that length depends only on the joints between the
crossing's body and the bodies further along the path, and for those joints its
derivative is the cable's own (the path before the crossing does not move with them).
So the sliding tendon is a MuJoCo *fixed* tendon over those joints whose coefficients are
the cable's current moment arms dL/dq (refreshed with the friction limits): its velocity
is the sliding velocity, its MuJoCo ``frictionloss`` (a dry-friction constraint with
stiction) acts on that sliding and on nothing else, and its generalized force is the
tension drop F_k times d(sub-path)/dq, which is what a cable with tension
T_k = T_(k-1) - F_k in each segment exerts (virtual work). (A spatial tendon over the
sub-path gives the same, exactly, at twice the cost of the whole hand's step.) The
friction limit is set from the tension on each side: T_0 is the spring's tension at the
drum, T_k = T_(k-1) - F_k with F_k the friction force MuJoCo applied last
(``efc_force``), limit_k = max(T_(k-1), T_k) (1 - e^(-mu alpha_k)) with alpha_k the
crossing's wrap now. The fixed point of that update is eq. (4) in both directions
(pulling in: T_k = T_(k-1) e^(-mu alpha); paying out: T_k = T_(k-1) e^(mu alpha)).
"""

from __future__ import annotations

from typing import Sequence

import mujoco
import numpy as np

from hand_description.routing import Crossing, CrossingWraps, tendon_crossings

SLIDE_TAG = "@slide@"  # sliding tendon names: "<tendon>@slide@<body>"


def sliding_tendon_name(crossing: Crossing) -> str:
    return f"{crossing.tendon_name}{SLIDE_TAG}{crossing.body}"


def _ancestors(model: mujoco.MjModel, body: int) -> set[int]:
    out = set()
    while body > 0:
        out.add(body)
        body = int(model.body_parentid[body])
    return out


def _between(model: mujoco.MjModel, a: int, b: int) -> set[int]:
    """Bodies whose joints move body b relative to body a (tree path a..b)."""
    return _ancestors(model, a) ^ _ancestors(model, b)


def sliding_joints(model: mujoco.MjModel, crossing: Crossing) -> list[int]:
    """Hinge and slide joints the cable's sliding past ``crossing`` depends on."""
    adr, num = int(model.tendon_adr[crossing.tendon]), int(model.tendon_num[crossing.tendon])
    bodies = []
    for e in range(adr, adr + num):
        obj = int(model.wrap_objid[e])
        site = int(model.wrap_type[e]) == int(mujoco.mjtWrap.mjWRAP_SITE)
        bodies.append(int(model.site_bodyid[obj] if site else model.geom_bodyid[obj]))
    first = crossing.elements[0] - adr
    here = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, crossing.body)
    after, before = set(), set()
    for b in bodies[first:]:
        after |= _between(model, here, b)
    for b in bodies[:first]:
        before |= _between(model, here, b)
    scalar = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    out = []
    for body in sorted(after - before):
        for j in range(model.body_jntadr[body], model.body_jntadr[body] + model.body_jntnum[body]):
            if int(model.jnt_type[j]) in scalar:
                out.append(int(j))
    return out


def add_sliding_tendons(spec: mujoco.MjSpec, crossings: Sequence[Crossing],
                        model: mujoco.MjModel) -> list[Crossing]:
    """Add one fixed tendon per crossing to ``spec`` (``model``: ``spec`` compiled as is,
    where the crossings were read). Returns the crossings that slide with some joint."""
    # Start from the moment arms at the initial posture: MuJoCo sizes each constraint's
    # softness from the tendon's weight there (tendon_invweight0), so they must be real.
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    jac = _dense_jacobian(model, data)
    kept = []
    for c in crossings:
        joints = sliding_joints(model, c)
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in joints]
        if not joints or not all(names):
            continue  # no sliding here, or joints MjSpec cannot name: no friction there
        tendon = spec.add_tendon(name=sliding_tendon_name(c))
        tendon.frictionloss = 0.0  # set at run time from the tension
        tendon.group = 5
        for j, name in zip(joints, names):
            tendon.wrap_joint(name, float(jac[c.tendon, model.jnt_dofadr[j]]))
        kept.append(c)
    return kept


def _dense_jacobian(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """dL/dqvel of every tendon, (ntendon, nv); MuJoCo 4 keeps it sparse."""
    if not hasattr(model, "ten_J_rownnz"):
        return data.ten_J.reshape(model.ntendon, model.nv).copy()
    jac = np.zeros((model.ntendon, model.nv))
    rows = np.repeat(np.arange(model.ntendon), model.ten_J_rownnz)
    jac[rows, model.ten_J_colind[:len(rows)]] = data.ten_J[:len(rows)]
    return jac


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
        # each sliding tendon's wrap entries: their joint's dof and the cable's row
        elems, dofs, rows = [], [], []
        for k, c in enumerate(self.crossings):
            t = self.slide_ids[k]
            for e in range(model.tendon_adr[t], model.tendon_adr[t] + model.tendon_num[t]):
                elems.append(e)
                dofs.append(model.jnt_dofadr[model.wrap_objid[e]])
                rows.append(c.tendon)
        self._coef_elems = np.asarray(elems, dtype=int)
        self._coef_dofs = np.asarray(dofs, dtype=int)
        self._coef_rows = np.asarray(rows, dtype=int)
        self._jac_rows = (np.repeat(np.arange(model.ntendon), model.ten_J_rownnz)
                          if hasattr(model, "ten_J_rownnz") else None)
        self._jac = np.zeros((model.ntendon, model.nv))
        self.limits = np.zeros(len(self.crossings))
        self._full = np.zeros(model.ntendon)
        self._friction_type = int(mujoco.mjtConstraint.mjCNSTR_FRICTION_TENDON)
        self.tension_after = np.zeros(len(self.crossings))  # far side of each crossing, N
        self.alpha = np.zeros(len(self.crossings))

    def friction_forces(self, data: mujoco.MjData) -> np.ndarray:
        """Signed friction force MuJoCo applied on each sliding tendon last step, N."""
        out = np.zeros(len(self.crossings))
        nefc = data.nefc
        if nefc == 0:
            return out
        # friction rows come first in MuJoCo's constraint order (after equality rows)
        rows = np.flatnonzero(data.efc_type[:nefc] == self._friction_type)
        if rows.size:
            self._full[:] = 0.0
            self._full[data.efc_id[rows]] = data.efc_force[rows]
            out = self._full[self.slide_ids]
        return out

    def _set_moment_arms(self, data: mujoco.MjData) -> None:
        """Fixed-tendon coefficients = the cables' dL/dq now (data after mj_tendon)."""
        m = self.model
        if self._jac_rows is None:  # MuJoCo 3: dense ten_J
            jac = data.ten_J.reshape(m.ntendon, m.nv)
        else:
            nnz = len(self._jac_rows)
            jac = self._jac
            jac[self._jac_rows, m.ten_J_colind[:nnz]] = data.ten_J[:nnz]
        m.wrap_prm[self._coef_elems] = jac[self._coef_rows, self._coef_dofs]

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
        self._set_moment_arms(data)
        self.limits = np.maximum(t_before, t_after) * (1.0 - np.exp(-self.mu * self.alpha))
        self.limits[t0 <= 0.0] = 0.0  # a slack cable carries nothing, so rubs nowhere
        self.tension_after = t_after
        self.model.tendon_frictionloss[self.slide_ids] = self.limits
        return self.limits

