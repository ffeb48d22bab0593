"""Rigid-body terms of seed 003_9124894946db046b eq. (1), from MuJoCo on the controller's
own copy of the hand model (never the simulator's): M(q), C(q,q')q' + G(q), the passive
joint torques tau_c (return springs, damping) and the fingertip Jacobians."""

from __future__ import annotations

from typing import Sequence

import mujoco
import numpy as np

from hand_description import HandModel


class HandDynamics:
    """M, bias and passive forces and tip Jacobians at (q, q'), in the fixed joint order (hand_description).

    The copy has contacts and constraints off (the controller wants the free-motion
    model) and no springs on the tendons it drives (their tension is what the controller
    decides); `passive_tendons`, which no actuator pulls, keep theirs: like the joints'
    return springs they are part of the hand the controller works against."""

    def __init__(self, hand: HandModel, passive_tendons: Sequence[int] = ()) -> None:
        self.hand = hand
        self.model = hand.make_model(scene=False)
        m = self.model
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(
            mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        driven = np.setdiff1d(np.arange(m.ntendon), np.asarray(passive_tendons, dtype=int))
        m.tendon_stiffness[driven] = 0.0
        m.tendon_damping[driven] = 0.0
        self.data = mujoco.MjData(m)
        self.qpos = np.asarray(hand.qpos_index)
        self.dof = np.asarray(hand.dof_index)
        self._M = np.zeros((m.nv, m.nv))
        self._jacp = np.zeros((3, m.nv))
        self._jacr = np.zeros((3, m.nv))
        self.tip_sites = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, s)
                          for s in hand.tip_site_names]
        self._frictionloss = m.dof_frictionloss[self.dof].copy()
        self._damping = m.dof_damping[self.dof].copy()

    def update(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Evaluate kinematics, inertia and velocity terms at (q, q')."""
        d = self.data
        d.qpos[self.qpos] = q
        d.qvel[self.dof] = qd
        mujoco.mj_fwdPosition(self.model, d)
        mujoco.mj_fwdVelocity(self.model, d)

    def mass_matrix(self) -> np.ndarray:
        """M(q) over the hand joints, (n, n) kg m^2 (armature included)."""
        if hasattr(self.data, "qM"):  # MuJoCo 3: mj_fullM(m, dst, qM)
            mujoco.mj_fullM(self.model, self._M, self.data.qM)
        else:  # MuJoCo 4: mj_fullM(m, d, dst)
            mujoco.mj_fullM(self.model, self.data, self._M)
        return self._M[np.ix_(self.dof, self.dof)]

    def bias(self) -> np.ndarray:
        """C(q, q') q' + G(q), N m (MuJoCo's qfrc_bias)."""
        return self.data.qfrc_bias[self.dof].copy()

    def spring(self) -> np.ndarray:
        """The return springs' joint torques at q (and the passive tendons' springs'), N m
        (MuJoCo's qfrc_spring)."""
        return self.data.qfrc_spring[self.dof].copy()

    def damping(self, velocity: np.ndarray) -> np.ndarray:
        """Joint damping torque at `velocity`, N m (opposes it)."""
        return -self._damping * np.asarray(velocity)

    def passive(self) -> np.ndarray:
        """tau_c: joint return springs and damping acting on the joints, N m."""
        return self.data.qfrc_passive[self.dof].copy()

    def friction(self, velocity: np.ndarray, smoothing: float = 0.05) -> np.ndarray:
        """tau_mu: Coulomb joint friction opposing `velocity` (seed 001: coefficient 0.1,
        as the model's frictionloss), smoothed over `smoothing` rad/s to avoid chatter."""
        return self._frictionloss * np.tanh(np.asarray(velocity) / smoothing)

    def tip_jacobians(self) -> np.ndarray:
        """(n_fingers, 6, n) world-frame translational and rotational Jacobians of the
        `<finger>_tip` sites over the hand joints."""
        out = np.zeros((len(self.tip_sites), 6, len(self.dof)))
        for i, site in enumerate(self.tip_sites):
            mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, site)
            out[i, :3] = self._jacp[:, self.dof]
            out[i, 3:] = self._jacr[:, self.dof]
        return out

    def tip_rotations(self) -> np.ndarray:
        """(n_fingers, 3, 3) world orientation of each tip site frame."""
        return self.data.site_xmat[self.tip_sites].reshape(-1, 3, 3).copy()

    def external_torque(self, tip_wrenches: np.ndarray) -> np.ndarray:
        """J^T F: the joint torques of wrenches (force N, torque N m about the site, in
        each `<finger>_tip` frame) that the environment exerts on the fingertips."""
        w = np.nan_to_num(np.asarray(tip_wrenches, dtype=float))
        rot = self.tip_rotations()
        world = np.concatenate([np.einsum("nij,nj->ni", rot, w[:, :3]),
                                np.einsum("nij,nj->ni", rot, w[:, 3:])], axis=1)
        return np.einsum("nkj,nk->j", self.tip_jacobians(), world)
