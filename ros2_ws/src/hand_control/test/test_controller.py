"""The control law on random and adversarial targets: bounded commands, no exceptions;
and its dynamics terms checked against physics it did not compute."""

import mujoco
import numpy as np
import pytest

from hand_control.controller import TendonController
from hand_control.dynamics import HandDynamics
from hand_description import load_hand

HAND = load_hand("pupin")
RNG = np.random.default_rng(3)
LO, HI = HAND.joint_limits.T
SERVO_LO, SERVO_HI = HAND.ctrl_range.T


def within_limits(out, ctl):
    assert np.all(out.tensions >= 0) and np.all(out.tensions <= ctl.f_max)
    assert np.all(out.servo_positions >= SERVO_LO) and np.all(out.servo_positions <= SERVO_HI)
    assert np.all(np.isfinite(out.servo_positions))


@pytest.mark.parametrize("mode", ["computed_torque", "pd"])
def test_random_and_adversarial_targets_give_bounded_commands(mode):
    ctl = TendonController(HAND, mode=mode)
    bad = [np.nan, np.inf, -np.inf, 1e6, -1e6, 1e300]
    for k in range(300):
        q = LO + RNG.random(23) * (HI - LO)
        qd = RNG.normal(0, 2, 23)
        q_d = RNG.normal(0, 5, 23)             # mostly beyond the joint limits
        qd_d = RNG.normal(0, 50, 23)
        qdd_d = RNG.normal(0, 1e5, 23)          # huge accelerations
        eff = RNG.normal(0, 10, 23)
        for arr in (q_d, qd_d, qdd_d, eff):
            mask = RNG.random(23) < 0.2
            arr[mask] = RNG.choice(bad, mask.sum())
        out = ctl.update(q, qd, q_d, qd_d, qdd_d, eff, np.full((5, 6), np.nan), dt=0.004)
        within_limits(out, ctl)
        assert np.all(np.abs(out.error) <= (HI - LO) + 1e-9)  # targets clamped to limits


def test_infeasible_target_reports_residual():
    ctl = TendonController(HAND)
    q = np.zeros(23)
    want = np.zeros(23)
    want[HAND.joint_names.index("index_mcp")] = -1e4  # pull a joint beyond extension: no tendon can
    out = ctl.update(q, np.zeros(23), q, qdd_d=want)
    within_limits(out, ctl)
    assert out.residual[HAND.joint_names.index("index_mcp")] > 1e-3


def test_measured_state_must_be_finite():
    ctl = TendonController(HAND)
    with pytest.raises(ValueError):
        ctl.update(np.full(23, np.nan), np.zeros(23), np.zeros(23))


@pytest.mark.parametrize("lead", [-0.1, 1.5, float("nan")])
def test_approach_lead_outside_0_1_is_refused(lead):
    with pytest.raises(ValueError, match="approach_lead"):
        TendonController(HAND, approach_lead=lead)


def test_drums_lead_a_step_by_the_catch_up_speed():
    """A step (no trajectory speed): with the lead, each flexor's drum is set further on
    (more cable wound) than without, by servo_lag x its cable speed; none in "pd" mode."""
    q = np.zeros(HAND.n_joints)
    q_d = q.copy()
    q_d[HAND.joint_names.index("index_pip")] = 0.5
    out = {lead: TendonController(HAND, approach_lead=lead).update(q, q * 0, q_d)
           for lead in (0.0, 0.5)}
    pip = HAND.servo_names.index("index_pip_servo")
    assert out[0.5].servo_positions[pip] > out[0.0].servo_positions[pip]
    np.testing.assert_allclose(out[0.5].tensions, out[0.0].tensions)  # same torque, tensions


def test_gravity_and_inertia_match_a_mujoco_inverse_dynamics_of_the_simulator_model():
    """Independent oracle: mj_inverse on the simulator's scene model (a different MjModel)
    gives the torque for a chosen acceleration; M qdd + bias must agree."""
    dyn = HandDynamics(HAND)
    model = HAND.make_model(scene=True)
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(
        mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    model.jnt_stiffness[:] = model.dof_damping[:] = model.tendon_stiffness[:] = 0.0
    data = mujoco.MjData(model)
    for _ in range(5):
        q = LO + RNG.random(23) * (HI - LO)
        qd, qdd = RNG.normal(0, 1, 23), RNG.normal(0, 20, 23)
        dyn.update(q, qd)
        mine = dyn.mass_matrix() @ qdd + dyn.bias()
        data.qpos[:] = model.qpos0
        data.qvel[:] = 0
        data.qacc[:] = 0
        data.qpos[HAND.qpos_index], data.qvel[HAND.dof_index] = q, qd
        data.qacc[HAND.dof_index] = qdd
        mujoco.mj_inverse(model, data)
        np.testing.assert_allclose(mine, data.qfrc_inverse[HAND.dof_index], rtol=1e-6,
                                   atol=1e-9)


def test_tip_force_torque_is_the_virtual_work_of_a_finite_displacement():
    """J^T F against finite differences of the tip position (HandModel.tip_positions)."""
    dyn = HandDynamics(HAND)
    q = np.full(23, 0.3)
    dyn.update(q, np.zeros(23))
    finger = HAND.finger_names.index("index")
    wrench = np.zeros((5, 6))
    wrench[finger, :3] = [0.0, 0.0, 5.0]  # 5 N in the tip frame
    tau = dyn.external_torque(wrench)
    force_world = dyn.tip_rotations()[finger] @ wrench[finger, :3]
    eps = 1e-6
    for j in [HAND.joint_names.index(n) for n in ("index_mcp", "index_pip", "index_dip",
                                                   "wrist_pitch")]:
        dq = np.zeros(23)
        dq[j] = eps
        # tip_positions are in the forearm frame = world here (the forearm is the root)
        dp = (HAND.tip_positions(q + dq)[finger] - HAND.tip_positions(q - dq)[finger]) / (2 * eps)
        assert tau[j] == pytest.approx(force_world @ dp, rel=1e-4, abs=1e-9)


@pytest.mark.parametrize("band", ["capstan_band", "friction_band"])
def test_negative_friction_bands_are_refused(band):
    with pytest.raises(ValueError, match=band):
        TendonController(HAND, **{band: -0.01})
