"""The simulation core on the real pupin model (no middleware)."""

from pathlib import Path

import numpy as np
import pytest

from hand_description import HandModel, load_hand
from hand_sim.scenes import palm_frame, scene_objects
from hand_sim.simulation import HandSimulation

from hand_sim.scripted_grasp import closing_targets


# A tendon-driven finger that is not ours: joints, a spatial tendon, a tendon motor.
FINGER_MJCF = Path(__file__).with_name("two_link_finger.xml")


@pytest.fixture(scope="module")
def hand():
    return load_hand("pupin")


@pytest.fixture
def sim(hand):
    return HandSimulation(hand)


def servo(hand, name):
    return np.array([hand.servo_names.index(name)])


def test_drum_target_flexes_the_index_finger(hand, sim):
    mcp = hand.joint_names.index("index_mcp")
    sim.set_targets(servo(hand, "index_mcp_servo"), np.array([2.0]))
    sim.step(1000)
    assert sim.joint_positions()[mcp] > 0.5
    assert sim.joint_efforts()[mcp] > 0  # the tendon drives the flexion


def _drum_speed(hand, sim, servo_name, load_torque=0.0):
    """Cruise speed of a drum (rad/s, measured on the drum) moving 0 -> 4.5 rad with its
    spring removed and a constant load torque resisting it."""
    sim.model.tendon_stiffness[:] = 0.0  # unloaded by the finger
    i = hand.servo_names.index(servo_name)
    dof = sim.drum_dof[hand.tendon_names.index(servo_name.replace("_servo", "_tendon"))]
    sim.data.qfrc_applied[dof] = -load_torque / hand.drum_radius  # at the cable
    sim.set_targets(np.array([i]), np.array([4.5]))
    speeds = []
    for _ in range(600):
        sim.step(1)
        speeds.append(sim.actuator_velocities()[i])
    return np.array(speeds)


def test_unloaded_drum_turns_at_the_s3305_no_load_speed(hand, sim):
    """Seed 003 Table 1: 5.00 rad/s without load, measured on the drum itself."""
    speeds = _drum_speed(hand, sim, "index_pip_servo")
    assert speeds.max() <= hand.servo_speed * 1.01
    assert np.mean(speeds[200:500]) == pytest.approx(hand.servo_speed, rel=0.02)


def test_loaded_drum_follows_the_torque_speed_line(hand, sim):
    """A DC servo under half its stall torque turns at half its no-load speed (seed 003
    Table 1: 0.89 N*m stall, 5.00 rad/s no load, linear between)."""
    speeds = _drum_speed(hand, sim, "index_pip_servo", load_torque=0.5 * hand.servo_torque)
    assert np.mean(speeds[300:500]) == pytest.approx(0.5 * hand.servo_speed, rel=0.05)


def test_tension_is_k_times_stretch_only_when_taut(hand, sim):
    sim.set_targets(servo(hand, "index_mcp_servo"), np.array([1.5]))
    sim.step(800)
    theta = sim.actuator_positions()[: hand.n_tendons]
    stretch = hand.drum_radius * theta - sim.tendon_excursions()
    tension = sim.tendon_tensions()
    assert np.all(tension >= 0)
    taut = stretch > 1e-4
    assert taut[hand.tendon_names.index("index_mcp_tendon")]
    np.testing.assert_allclose(tension[taut], hand.spring_stiffness * stretch[taut], rtol=0.01)
    assert np.all(tension[stretch < 0] == 0)  # slack tendons carry nothing


def test_estop_relaxes_the_hand(hand, sim):
    sim.set_targets(np.arange(hand.n_tendons), np.full(hand.n_tendons, 2.0))
    sim.step(1000)
    flexed = sim.joint_positions()[: hand.n_tendons].sum()
    sim.set_estop(True)
    sim.step(3000)
    assert sim.joint_positions()[: hand.n_tendons].sum() < 0.3 * flexed
    assert sim.tendon_tensions().max() < 1.0 and np.all(sim.actuator_efforts() == 0)
    sim.set_targets(np.arange(3), np.ones(3))  # ignored while stopped
    assert np.all(sim.targets[:3] != 1.0)


def test_reset_restores_initial_state(hand):
    sim = HandSimulation(hand, scene_objects("sphere", hand))
    q0, ball0 = sim.joint_positions(), sim.object_position("sphere")
    sim.set_targets(np.arange(hand.n_tendons), np.full(hand.n_tendons, 2.5))
    sim.step(1500)
    assert not np.allclose(sim.joint_positions(), q0, atol=1e-3)
    sim.reset()
    np.testing.assert_array_equal(sim.joint_positions(), q0)
    np.testing.assert_array_equal(sim.object_position("sphere"), ball0)
    assert sim.time == 0.0


def test_sphere_grasp_holds_for_two_seconds(hand):
    """Seed 004's 2.75 cm sphere in the palm; scripted closing; gravity on."""
    sim = HandSimulation(hand, scene_objects("sphere", hand))
    palm, _ = palm_frame(hand)
    sim.set_targets(np.arange(len(hand.servo_names)), closing_targets(hand))
    sim.step(1000)  # closing: ~0.5 s of servo travel at 5 rad/s, then settling
    held_at = sim.object_position("sphere")
    touching = set()
    for _ in range(20):  # 2 s of simulated time
        sim.step(100)
        force = np.linalg.norm(sim.tip_wrenches()[:, :3], axis=1)
        touching |= {f for f, n in zip(hand.finger_names, force) if n > 0.5}
        # In the hand: within a finger's reach of the palm centre all along.
        assert np.linalg.norm(sim.object_position("sphere") - palm) < 0.07
    assert np.linalg.norm(sim.object_position("sphere") - held_at) < 0.02  # no slipping out
    assert len(touching) >= 3, touching
    assert sim.tendon_tensions().max() <= hand.rated_tension


def test_tip_wrench_is_zero_without_contact(hand, sim):
    sim.step(10)
    assert np.all(sim.tip_wrenches() == 0)


def test_tf_covers_links_and_tips_with_unit_quaternions(hand, sim):
    parents = {child: parent for parent, child in sim.tf_frames}
    assert {"forearm", "index_distal", "index_tip"} <= set(parents)
    assert parents["index_tip"] == "index_distal" and parents["forearm"] == "world"
    poses = sim.tf_poses()
    np.testing.assert_allclose(np.linalg.norm(poses[:, 3:], axis=1), 1.0)


def test_tf_poses_compose_to_mujoco_world_poses(hand, sim):
    """Chaining parent->child transforms from the world reproduces MuJoCo's xpos."""
    from scipy.spatial.transform import Rotation
    sim.set_targets(np.arange(hand.n_tendons), np.full(hand.n_tendons, 1.5))
    sim.step(500)
    pose = dict(zip([c for _, c in sim.tf_frames], sim.tf_poses()))
    parents = {child: parent for parent, child in sim.tf_frames}

    def world(frame):
        if frame == "world":
            return np.zeros(3), Rotation.identity()
        p, r = world(parents[frame])
        return p + r.apply(pose[frame][:3]), r * Rotation.from_quat(pose[frame][3:])

    import mujoco
    body = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, "index_distal")
    np.testing.assert_allclose(world("index_distal")[0], sim.data.xpos[body], atol=1e-9)
    np.testing.assert_allclose(world("index_tip")[0], sim.site_position("index_tip"), atol=1e-9)


def test_a_foreign_mjcf_finger_runs():
    finger = HandModel.from_mjcf(FINGER_MJCF)
    sim = HandSimulation(finger, scene=False)
    assert finger.joint_names == ["knuckle", "middle_joint"]
    assert finger.tendon_names == ["flexor"] and finger.servo_names == ["flexor_motor"]
    sim.set_targets(np.array([0]), np.array([-5.0]))  # the motor pulls the tendon
    sim.step(500)
    assert sim.tendon_tensions()[0] > 0
    assert sim.joint_positions().sum() > 0.3  # the finger curls


def test_joint_efforts_are_P_times_tension(hand, sim):
    """Reported finger-joint torques are eq. (2), tau = P(q) f, with hand_description's P."""
    sim.set_targets(np.arange(hand.n_tendons), np.full(hand.n_tendons, 1.8))
    sim.step(800)
    tension = sim.tendon_tensions()
    assert tension.max() > 1.0
    expected = hand.P(sim.joint_positions()) @ tension
    # (P is evaluated with the drums at 0; their travel shifts wrap points by microns)
    np.testing.assert_allclose(sim.joint_efforts()[:20], expected[:20], rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("preset", ["dexterous17", "human22"])
def test_every_preset_simulates(preset):
    """The other presets drive their joints with position servos and no tendons."""
    other = load_hand(preset)
    sim = HandSimulation(other, scene_objects("sphere", other))
    sim.set_targets(np.arange(len(other.servo_names)), np.full(len(other.servo_names), 0.3))
    sim.step(800)
    assert sim.tendon_tensions().shape == (0,)
    moved = sim.joint_positions() > 0.1
    assert moved.sum() >= 0.8 * other.n_joints


@pytest.mark.parametrize("scene", ["empty", "sphere"])
def test_no_command_stretches_a_tendon_past_the_rated_tension(hand, scene):
    # Whatever the servos are told (a fist at full travel, then half the fingers let go
    # while the wrist and forearm swing end to end, then bang-bang at random), the series
    # spring never pulls past the one tendon limit. The servo's stall torque alone let
    # it reach 93 N of 89 N here; a set-point limit applied only every 10 ms, 89.8 N.
    sim = HandSimulation(hand, scene_objects(scene, hand))
    names = hand.servo_names
    every = np.arange(len(names))
    some = np.array([i for i, n in enumerate(names) if "_mcp_" in n or "_pip_" in n])
    wrist = np.array([i for i, n in enumerate(names) if n.startswith(("wrist", "forearm"))])
    peak = 0.0

    def run(steps):
        nonlocal peak
        for _ in range(steps):
            sim.step(1)
            peak = max(peak, float(sim.tendon_tensions().max()))

    sim.set_targets(every, sim.ctrl_upper)
    run(1500)
    sim.set_targets(some, sim.ctrl_lower[some])
    run(1000)
    for k in range(6):
        sim.set_targets(wrist, (sim.ctrl_upper if k % 2 else sim.ctrl_lower)[wrist])
        run(300)
    rng = np.random.default_rng(3)
    for _ in range(4):
        sim.set_targets(every, np.where(rng.random(len(names)) < 0.5, sim.ctrl_lower,
                                        sim.ctrl_upper))
        run(300)
    print(f"peak tension {peak:.2f} N of {hand.rated_tension:g} N")
    assert 60.0 < peak <= hand.rated_tension, peak  # it does pull hard, and no harder
