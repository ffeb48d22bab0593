"""The demo's presenter places the sphere where the demonstrated grasp closes: with a
perfect capture (the demonstrator's true joint angles through the capture's retargeting,
30 frames a second) the controller closes the robot on the presented sphere and, once the
presenter lets go, it stays in the hand. Judged from MuJoCo's state: positions and the
fingertips' contact forces on the sphere."""

import numpy as np
import pytest

from hand_bringup.demo_presenter import retargeted_closed_posture, write_presented_sphere
from hand_control.controller import TendonController
from hand_control.trajectory import TrajectoryFollower, TrajectoryPoint
from hand_description import load_hand
from hand_sim.demonstrator import Demonstrator
from hand_sim.grasp_evaluation import in_frame
from hand_sim.scenes import scene_objects
from hand_sim.simulation import HandSimulation
from hand_skill_capture.retarget import HUMAN_JOINTS, Retargeter

HAND = load_hand("pupin")
PERIOD = 0.004  # the controller's 250 Hz


def follow_demonstration(grasp, scene_path, release_at=4.0, after=2.0):
    """(moved before release in the world, moved after it relative to the palm, m;
    fingers pressing at the end)."""
    with Demonstrator(grasp, loop=False) as demo:
        trajectory, names = demo.trajectory, list(demo.hand.joint_names)
    order = [names.index(n) for n in HUMAN_JOINTS]
    retarget = Retargeter.from_yaml(robot=HAND)
    sim = HandSimulation(HAND, scene_objects(str(scene_path), HAND), present=True)
    ctl = TendonController(HAND)
    follower = TrajectoryFollower(HAND.joint_names, *HAND.joint_limits.T, 3.0, 40.0, 0.2)
    follower.hold(sim.joint_positions(), 0.0)
    start = sim.object_position("sphere")
    t, frame, pending, ref0, before, after_moved = 0.0, -1, None, None, 0.0, 0.0
    while t < release_at + after:
        if int(t * 30) != frame:  # a new camera frame: its retargeted target
            frame = int(t * 30)
            human, _ = trajectory(frame / 30.0)
            follower.set(t, None, HAND.joint_names,
                         [TrajectoryPoint(0.0, retarget(human[order]).positions)])
        ref = follower.sample(t)
        out = ctl.update(sim.joint_positions(), sim.joint_velocities(), ref.position,
                         ref.velocity, ref.acceleration, ref.effort, dt=PERIOD)
        if pending is not None:  # one period of transport delay, as over DDS
            sim.set_targets(np.arange(len(HAND.servo_names)), pending)
        pending = out.servo_positions
        sim.step(round(PERIOD / sim.timestep))
        t += PERIOD
        rel = in_frame(sim.object_position("sphere"), *sim.body_pose("palm"))
        if ref0 is None:
            before = max(before, float(np.linalg.norm(sim.object_position("sphere") - start)))
            if t >= release_at:
                assert sim.release_objects() == ["sphere"]
                ref0 = rel
        else:
            after_moved = max(after_moved, float(np.linalg.norm(rel - ref0)))
    touching = [f for f, v in zip(HAND.finger_names, sim.tip_object_forces("sphere"))
                if v > 0.1]
    return before, after_moved, touching


def test_a_perfectly_captured_precision_grasp_holds_the_presented_sphere(tmp_path):
    path, centre, misfit = write_presented_sphere("precision", HAND, tmp_path / "p.yaml")
    assert misfit < 0.006  # the closed fingertips lie near one sphere's surface
    before, after, touching = follow_demonstration("precision", path)
    assert before < 0.002, f"the presenter let the sphere move {1000 * before:.1f} mm"
    assert after < 0.005, f"the sphere moved {1000 * after:.1f} mm after the release"
    assert len(touching) >= 3 and "thumb" in touching, touching


def test_on_the_palm_centre_the_same_grasp_touches_it_with_the_thumb_alone(tmp_path):
    """Why the demo does not present it on the palm (hand_sim's "sphere" scene): the
    retargeted fingertips close 50-90 mm above the palm."""
    sim = HandSimulation(HAND, scene_objects("sphere", HAND))
    sim.data.qpos[sim.joint_qpos] = retargeted_closed_posture("precision", HAND)
    import mujoco
    mujoco.mj_forward(sim.model, sim.data)
    near = [f for f, s in zip(HAND.finger_names, sim.tip_sites)
            if np.linalg.norm(sim.data.site_xpos[s] - sim.object_position("sphere")) < 0.04]
    assert near == ["thumb"], near


@pytest.mark.parametrize("grasp", ["precision", "prehensile"])
def test_presented_sphere_file_is_a_hand_sim_scene(tmp_path, grasp):
    path, centre, _ = write_presented_sphere(grasp, HAND, tmp_path / f"{grasp}.yaml")
    (obj,) = scene_objects(str(path), HAND)
    assert obj.name == "sphere" and obj.size == (0.0275,)
    np.testing.assert_allclose(obj.pos, centre, atol=1e-6)
