"""The controller's core on tendon hands that are none of ours (no middleware): the MJCF
fixtures of hand_description/test/mjcf_hands. gripper2: two fingers, each a flexor
pulled by a tendon motor and a passive elastic extensor, a wrist position servo (3
actuators, 4 tendons). hand3: three fingers on drum servos through series springs, drums
of two sizes, a thumb abduction motor, the actuators listed out of tendon order.
Oracles: MuJoCo's own arrays on the hand's model (spring lengths, actuator forces,
tendon Jacobian) and the simulator, not the controller's arithmetic."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from hand_control.controller import TendonController
from hand_control.finger_groups import finger_problems
from hand_description import HandModel
from hand_sim.simulation import HandSimulation

HANDS = Path(__file__).resolve().parents[2] / "hand_description" / "test" / "mjcf_hands"

# a division by zero (a drum radius of 0) or an overflow is a failure here, not a warning
pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")


def mjcf_hand(name: str) -> HandModel:
    return HandModel.from_mjcf(HANDS / f"{name}.xml")


def servo(hand: HandModel, name: str) -> int:
    return hand.servo_names.index(name)


def joint(hand: HandModel, name: str) -> int:
    return hand.joint_names.index(name)


@pytest.mark.parametrize("name", ["gripper2", "hand3"])
def test_the_controller_commands_each_hand_for_any_joint_state(name):
    """Built at start, then any joint state and target (moving ones too) give finite
    commands inside every limited control range, and tensions within the limits."""
    hand = mjcf_hand(name)
    ctl = TendonController(hand)
    rng = np.random.default_rng(5)
    lo, hi = hand.joint_limits.T
    n = hand.n_joints
    model = hand.make_model()
    limited = model.actuator_ctrllimited.astype(bool)
    for _ in range(100):
        out = ctl.update(rng.uniform(lo, hi), rng.normal(0, 1, n), rng.uniform(lo, hi),
                         rng.normal(0, 2, n), dt=0.004)
        cmd = out.servo_positions
        assert cmd.shape == (len(hand.servo_names),) and np.all(np.isfinite(cmd))
        assert np.all(cmd[limited] >= hand.ctrl_range[limited, 0])
        assert np.all(cmd[limited] <= hand.ctrl_range[limited, 1])
        assert np.all(out.tensions >= 0) and np.all(out.tensions <= ctl.f_max)
        np.testing.assert_array_equal(out.tensions[ctl.transmissions.passive_tendons], 0.0)


def test_each_drum_servo_winds_its_own_tendon():
    """hand3's drum servos are listed out of tendon order and the thumb's drum is smaller
    (4 mm, the others 5 mm): set each drum slide of the model to the angle commanded to
    its servo (slide = angle / gear, MuJoCo's actuator length) at the posture, and every
    series spring pulls the drum-side tension the controller wanted (MuJoCo's springs)."""
    hand = mjcf_hand("hand3")
    ctl = TendonController(hand, servo_lag=0.0)  # no lead: the angle of the tension itself
    q = np.array([0.0, 0.3, 0.2, 0.5, 0.3, 0.4, 0.4])
    goal = q + np.array([0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1])
    out = ctl.update(q, np.zeros(7), goal, np.zeros(7))
    assert out.motor_tensions.min() > 0.5
    model = hand.make_model()
    data = mujoco.MjData(model)
    data.qpos[hand.qpos_index] = q
    drums = [a for a in range(model.nu) if hand.servo_names[a].endswith("_drum_servo")]
    for a in drums:
        lo, hi = hand.ctrl_range[a]
        assert lo < out.servo_positions[a] < hi  # not clamped: the angle itself
        slide = model.jnt_qposadr[model.actuator_trnid[a, 0]]
        data.qpos[slide] = out.servo_positions[a] / model.actuator_gear[a, 0]
    mujoco.mj_forward(model, data)
    pull = model.tendon_stiffness * np.maximum(data.ten_length - model.tendon_lengthspring[:, 1],
                                               0.0)
    np.testing.assert_allclose(pull, out.motor_tensions, rtol=1e-6)


def test_a_moving_target_leads_each_drum_at_its_own_radius():
    """hand3 has no one drum radius (hand.drum_radius is 0): the drums' ramp-lag lead is
    the wanted cable speed over each drum's own radius, finite, no division by zero."""
    hand = mjcf_hand("hand3")
    ctl = TendonController(hand)
    assert hand.drum_radius == 0.0 and ctl.actuators.servo_lag > 0
    q = np.array([0.0, 0.3, 0.2, 0.5, 0.3, 0.4, 0.4])
    qd_d = np.full(7, 0.5)
    moving = ctl.update(q, np.zeros(7), q, qd_d)
    P = hand.P(q)
    tr = ctl.transmissions
    cable_speed = (P.T @ qd_d)[tr.drum_tendons]  # m/s of delta_h
    lead = ctl.actuators.servo_lag * cable_speed / hand.tendon_drum_radius[tr.drum_tendons]
    # the same tensions' angles plus the lead (the tensions differ with the motion's
    # friction direction: compare each to the angle of its own tension)
    base = hand.drum_angle_for_tension(moving.motor_tensions[tr.drum_tendons], q,
                                       tr.drum_tendons)
    np.testing.assert_allclose(moving.servo_positions[tr.drum_servos], base + lead, rtol=1e-9)


def test_tendon_motors_pull_the_wanted_tension():
    """gripper2's flexors are pulled by tendon motors: with the commanded controls in the
    model, MuJoCo's actuator force along each flexor (-gear * force) is the drum-side
    tension the controller wanted; the extensors (no actuator) are left out."""
    hand = mjcf_hand("gripper2")
    ctl = TendonController(hand)
    np.testing.assert_array_equal(ctl.transmissions.passive_tendons, [1, 3])
    q = np.array([0.1, 0.3, 0.3, 0.6, 0.2])
    out = ctl.update(q, np.zeros(5), q + 0.2, np.zeros(5))
    model = hand.make_model()
    data = mujoco.MjData(model)
    data.qpos[hand.qpos_index] = q
    data.ctrl[:] = out.servo_positions
    mujoco.mj_forward(model, data)
    motors = [servo(hand, "left_flexor_motor"), servo(hand, "right_flexor_motor")]
    flexors = [hand.tendon_names.index(t) for t in ("left_flexor", "right_flexor")]
    pull = -model.actuator_gear[motors, 0] * data.actuator_force[motors]
    assert pull.min() > 0.5
    np.testing.assert_allclose(pull, out.motor_tensions[flexors], rtol=1e-12)
    np.testing.assert_array_equal(out.tensions[[1, 3]], 0.0)
    # the wrist's position servo gets the wrist's target (led by its ramp lag at most
    # the approach speed)
    wrist = out.servo_positions[servo(hand, "wrist_servo")]
    assert abs(wrist - 0.3) <= ctl.actuators.servo_lag * ctl.approach_speed + 1e-12


def test_a_joint_motor_gives_what_the_tendons_do_not():
    """hand3's thumb abduction is turned by a motor: MuJoCo's actuator torque on it plus
    the tendons' share (their tensions through MuJoCo's tendon Jacobian) is the torque the
    control law wants there."""
    hand = mjcf_hand("hand3")
    ctl = TendonController(hand)
    q = np.array([0.1, 0.3, 0.2, 0.5, 0.3, 0.4, 0.4])
    goal = q.copy()
    goal[0] = 0.1005  # a small error: a torque well inside the motor's +-0.2 N m
    out = ctl.update(q, np.zeros(7), goal, np.zeros(7))
    model = hand.make_model()
    data = mujoco.MjData(model)
    data.qpos[hand.qpos_index] = q
    data.ctrl[servo(hand, "thumb_abd_motor")] = out.servo_positions[servo(hand, "thumb_abd_motor")]
    mujoco.mj_forward(model, data)
    abd = hand.dof_index[joint(hand, "thumb_abd")]
    jac = np.zeros((model.ntendon, model.nv))
    rows = np.repeat(np.arange(model.ntendon), model.ten_J_rownnz)
    jac[rows, model.ten_J_colind[:len(rows)]] = data.ten_J[:len(rows)]
    tendons = -jac[:, abd] @ out.tensions  # a pull shortens the path
    assert abs(out.torque[0]) > 1e-4
    assert data.qfrc_actuator[abd] + tendons == pytest.approx(out.torque[0], rel=1e-9)


@pytest.mark.parametrize("name, direct, target", [("hand3", "thumb_abd", 0.2),
                                                   ("gripper2", "wrist", 0.3)])
def test_the_controller_drives_the_simulated_hand(name, direct, target):
    """In-process on hand_sim's simulator, 250 Hz: the directly driven joint (a motor, a
    position servo) reaches its target and every finger's tendons curl it toward its
    flexion target. A command sent to the wrong actuator would move the wrong joint."""
    hand = mjcf_hand(name)
    sim = HandSimulation(hand, scene=False)
    ctl = TendonController(hand)
    goal = np.clip(np.full(hand.n_joints, 0.5), *hand.joint_limits.T)
    goal[joint(hand, direct)] = target
    period = 0.004
    servos = np.arange(len(hand.servo_names))
    for _ in range(375):  # 1.5 s
        out = ctl.update(sim.joint_positions(), sim.joint_velocities(), goal, dt=period)
        sim.set_targets(servos, out.servo_positions)
        sim.step(round(period / sim.timestep))
    q = sim.joint_positions()
    assert np.all(np.isfinite(q))
    assert q[joint(hand, direct)] == pytest.approx(target, abs=0.02)
    for finger in hand.finger_names:
        flex = [i for i, n in enumerate(hand.joint_names)
                if n.startswith(finger + "_") and n != direct]
        assert q[flex].sum() > 0.3, (finger, q[flex])


def test_passive_tendon_springs_are_part_of_the_hand_the_controller_works_against():
    """The controller's model drops the springs of the tendons it drives (it sets their
    tension) and keeps the passive extensors': its spring torques at a flexed posture are
    MuJoCo's, joints and extensors, of the gripper's own model."""
    hand = mjcf_hand("gripper2")
    ctl = TendonController(hand)
    q = np.array([0.0, 0.8, 0.9, 0.4, 1.1])
    ctl.dynamics.update(q, np.zeros(5))
    model = hand.make_model()
    data = mujoco.MjData(model)
    data.qpos[hand.qpos_index] = q
    mujoco.mj_forward(model, data)
    expected = data.qfrc_spring[hand.dof_index]  # the flexors have no spring in this model
    assert np.abs(expected[1:] - (-hand.joint_stiffness[1:] * q[1:])).min() > 1e-4
    np.testing.assert_allclose(ctl.dynamics.spring(), expected, rtol=1e-12)


def test_a_tendon_no_finger_name_claims_is_allocated_with_the_joints_it_moves(tmp_path):
    """Rename the gripper's left flexor "cable_a": no finger's name claims it, so it is
    allocated over the joints it moves (P != 0): the left finger's, as before."""
    xml = (HANDS / "gripper2.xml").read_text()
    path = tmp_path / "renamed.xml"
    path.write_text(xml.replace('name="left_flexor"', 'name="cable_a"')
                    .replace('tendon="left_flexor"', 'tendon="cable_a"'))
    renamed = HandModel.from_mjcf(path)
    driven = TendonController(renamed).transmissions.driven_tendons
    problems = [(list(f.joints), list(f.tendons)) for f in finger_problems(renamed, driven)]
    cable, right = renamed.tendon_names.index("cable_a"), renamed.tendon_names.index("right_flexor")
    assert problems == [([joint(renamed, "right_mcp"), joint(renamed, "right_pip")], [right]),
                        ([joint(renamed, "left_mcp"), joint(renamed, "left_pip")], [cable])]


GRIPPER_WRIST = '<position name="wrist_servo" joint="wrist" kp="2" kv="0.05" ctrlrange="-1 1"/>'
GRIPPER_FLEXOR = '<motor name="left_flexor_motor" tendon="left_flexor" ctrlrange="-20 0"/>'
UNSUPPORTED = [
    pytest.param(GRIPPER_WRIST, '<velocity name="wrist_servo" joint="wrist" kv="0.1"/>',
                 "cannot drive actuator 'wrist_servo': it is neither a position servo nor "
                 "a force actuator", id="velocity-servo-on-a-joint"),
    pytest.param(GRIPPER_WRIST, '<motor name="wrist_servo" site="left_tip" gear="0 0 1 0 0 0"/>',
                 "cannot drive actuator 'wrist_servo': its site transmission moves none",
                 id="site-transmission"),
    pytest.param(GRIPPER_FLEXOR, '<position name="left_flexor_motor" tendon="left_flexor" '
                 'kp="100"/>', "cannot drive actuator 'left_flexor_motor': it is no force "
                 "actuator on tendon 'left_flexor'", id="position-servo-on-a-tendon"),
    pytest.param(GRIPPER_FLEXOR, '<general name="left_flexor_motor" tendon="left_flexor" '
                 'dyntype="filter" dynprm="0.05" ctrlrange="-20 0"/>',
                 "cannot drive actuator 'left_flexor_motor': it has activation dynamics",
                 id="activation-dynamics"),
    pytest.param(GRIPPER_FLEXOR, '<motor name="left_flexor_motor" tendon="left_flexor" '
                 'ctrlrange="0 20"/>', "cannot drive actuator 'left_flexor_motor': it cannot "
                 "pull tendon 'left_flexor'", id="motor-that-only-pushes"),
    pytest.param(GRIPPER_FLEXOR, GRIPPER_FLEXOR + '<motor name="second" tendon="left_flexor" '
                 'ctrlrange="-20 0"/>', "cannot drive actuator 'second': tendon "
                 "'left_flexor' is already driven by 'left_flexor_motor'",
                 id="two-motors-on-one-tendon"),
    pytest.param(GRIPPER_FLEXOR, '<motor name="left_flexor_motor" tendon="left_flexor"/>',
                 "tendons left_flexor have no tension limit", id="unbounded-pull"),
]


@pytest.mark.parametrize("old, new, message", UNSUPPORTED)
def test_what_the_controller_cannot_drive_is_refused_when_it_is_built(tmp_path, old, new,
                                                                      message):
    """One sentence naming the actuator and what is wrong with it, at start (the node
    exits 2 with it), not an IndexError on the first joint state."""
    xml = (HANDS / "gripper2.xml").read_text()
    assert old in xml
    path = tmp_path / "variant.xml"
    path.write_text(xml.replace(old, new))
    hand = HandModel.from_mjcf(path)
    with pytest.raises(ValueError, match=message):
        TendonController(hand)
