"""The presenter: a weld to the world holds a scene object where the grasp closes on it
until it is released, as grasping benchmarks present an object, let the hand close, then
let go and check it stays. Checked with real MuJoCo against gravity: positions only."""

import numpy as np
import pytest

from hand_description import load_hand
from hand_sim.scenes import scene_objects
from hand_sim.scripted_grasp import closing_targets
from hand_sim.simulation import HandSimulation

HAND = load_hand("pupin")


def _moved(sim: HandSimulation, name: str, start: np.ndarray) -> float:
    return float(np.linalg.norm(sim.object_position(name) - start))


@pytest.mark.parametrize("scene", ["sphere", "cylinder"])
def test_presented_object_stays_put_until_released_then_falls_off_the_open_hand(scene):
    loose = HandSimulation(HAND, scene_objects(scene, HAND))
    start = loose.object_position(scene)
    loose.step(2000)
    # without the presenter it rolls off the open palm (the reason it exists)
    assert _moved(loose, scene, start) > 0.03

    sim = HandSimulation(HAND, scene_objects(scene, HAND), present=True)
    assert sim.presented == [scene]
    np.testing.assert_allclose(sim.object_position(scene), start)
    for _ in range(5):  # 5 s with the hand open: only the weld's sag under gravity
        sim.step(1000)
        assert _moved(sim, scene, start) < 0.001
    held_at = sim.object_position(scene)
    assert sim.release_objects() == [scene]
    assert sim.presented == [] and sim.release_objects() == []
    sim.step(1000)
    assert _moved(sim, scene, held_at) > 0.03  # released: free, and the open hand drops it


def test_closed_grasp_keeps_the_sphere_after_release():
    sim = HandSimulation(HAND, scene_objects("sphere", HAND), present=True)
    sim.set_targets(np.arange(len(HAND.servo_names)), closing_targets(HAND))
    sim.step(3000)  # the scripted grasp closes on the presented sphere
    assert sim.release_objects() == ["sphere"]
    released_at = sim.object_position("sphere")
    worst = 0.0
    for _ in range(20):  # 2 s after release, every 100 ms
        sim.step(100)
        worst = max(worst, _moved(sim, "sphere", released_at))
    assert worst < 0.005, f"the sphere moved {1000 * worst:.1f} mm after release"
    touching = [f for f, v in zip(HAND.finger_names, sim.tip_object_forces("sphere"))
                if v > 0.1]
    assert len(touching) >= 3 and "thumb" in touching, touching


def test_reset_engages_the_presenter_again():
    sim = HandSimulation(HAND, scene_objects("sphere", HAND), present=True)
    start = sim.object_position("sphere")
    sim.release_objects()
    sim.step(1000)
    assert _moved(sim, "sphere", start) > 0.01
    sim.reset()
    assert sim.presented == ["sphere"] and sim.time == 0.0
    np.testing.assert_allclose(sim.object_position("sphere"), start)
    sim.step(1000)
    assert _moved(sim, "sphere", start) < 0.001


def test_without_a_presenter_release_does_nothing():
    sim = HandSimulation(HAND, scene_objects("sphere", HAND))
    assert sim.presented == [] and sim.release_objects() == []
    assert sim.model.neq == 0  # the default scene model is as it was: no welds at all


@pytest.mark.parametrize("close", [True, False])
def test_grasp_evaluation_from_the_release_agrees_with_the_physics(close):
    """GraspEvaluation(start=release) judges the 2 s after the presenter lets go: held
    for the closed scripted grasp, not held when the open hand drops the sphere."""
    from hand_sim.grasp_evaluation import GraspEvaluation, in_frame

    sim = HandSimulation(HAND, scene_objects("sphere", HAND), present=True)
    if close:
        sim.set_targets(np.arange(len(HAND.servo_names)), closing_targets(HAND))
    ev = GraspEvaluation(HAND.finger_names, window=2.0, start=3.0)

    def sample():
        palm = sim.body_pose("palm")
        ev.add(sim.time, in_frame(sim.object_position("sphere"), *palm),
               sim.tip_object_forces("sphere"))

    for _ in range(300):  # before the release: ignored, whatever touches
        sim.step(10)
        sample()
    sim.release_objects()
    for _ in range(210):
        sim.step(10)
        sample()
    result = ev.result()
    assert result.first_contact == pytest.approx(3.0)
    assert "release at t = 3.00 s" in result.lines()[0]
    assert result.holds is close, result.lines()
    if not close:
        assert result.moved > 0.02
