"""The demonstrator's calibration phase (what a capture node without a subject skeleton
needs first): a flat, open, still hand, then finger motion, then the grasp, unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from hand_sim.demonstrator import Demonstrator
from hand_sim.kinect import camera_pose

CAL_S = 6.0


@pytest.fixture(scope="module")
def demos():
    with Demonstrator("cylindrical", calibration_s=CAL_S) as cal, \
            Demonstrator("cylindrical") as plain:
        yield cal, plain


def test_the_hand_is_flat_and_still_then_moves_every_finger(demos):
    cal, _ = demos
    names = cal.hand.joint_names
    flat_s = cal.calibration.flat_s
    assert 1.0 <= flat_s < CAL_S  # the capture's default: 15 frames = 0.5 s at 30 Hz
    markers = []
    for t in np.linspace(0.0, flat_s - 1e-3, 12):
        q, qd = cal.pose(t)
        assert np.all(q == 0.0) and np.all(qd == 0.0), t
        markers.append(cal.markers_in_camera())
    assert np.ptp(np.array(markers), axis=0).max() < 1e-9  # still: not one marker moves
    qs = np.array([cal.pose(t)[0] for t in np.linspace(flat_s, CAL_S, 400)])
    for finger in ("index", "middle", "ring", "little"):
        assert np.ptp(qs[:, names.index(f"{finger}_pip")]) > 0.8, finger
        assert np.ptp(qs[:, names.index(f"{finger}_abd")]) > 0.09, finger
    assert np.ptp(qs[:, names.index("thumb_abd")]) > 0.8


def test_the_motion_is_smooth_and_its_velocities_are_the_derivative(demos):
    cal, _ = demos
    dt = 1e-3
    t = np.arange(0.0, CAL_S + 2.0, dt)
    q = np.array([cal.pose(x)[0] for x in t])
    qd = np.array([cal.pose(x)[1] for x in t])
    assert np.abs(np.diff(q, axis=0)).max() < 0.01  # no jump anywhere, the handover too
    fd = np.gradient(q, dt, axis=0)
    assert np.abs(fd[2:-2] - qd[2:-2]).max() < 0.05


def test_the_grasp_after_it_is_the_grasp_without_it_and_the_object_comes_back(demos):
    cal, plain = demos
    for t in (0.0, 1.3, 2.4, 3.0, 4.9, 7.5):
        q_cal, qd_cal = cal.pose(CAL_S + t)
        obj_cal = cal.data.geom_xpos[cal._object].copy()
        q, qd = plain.pose(t)
        np.testing.assert_allclose(q_cal, q, atol=1e-12)
        np.testing.assert_allclose(qd_cal, qd, atol=1e-12)
        np.testing.assert_allclose(obj_cal, plain.data.geom_xpos[plain._object], atol=1e-12)
    # during the calibration the object is out of the camera's sight: beyond the wall
    # behind the hand, 100 m off (the fingers' moves would otherwise cross it)
    cal.pose(CAL_S / 2)
    pos, _ = camera_pose(cal.model, cal.data, cal.camera_id)
    assert np.linalg.norm(cal.data.geom_xpos[cal._object] - pos) > 50.0
    frame = cal.frame(CAL_S / 2)
    assert np.isinf(frame.true_depth).sum() < frame.true_depth.size  # it still renders


def test_a_bad_calibration_duration_is_refused():
    with pytest.raises(ValueError, match="calibration_s"):
        Demonstrator("open", calibration_s=-1.0)


@pytest.mark.parametrize("grasp", ["pinch", "open", "top"])
def test_every_kind_of_grasp_takes_a_calibration_phase_and_a_drifting_hand_holds_still(grasp):
    with Demonstrator(grasp, calibration_s=3.0, drift=0.05) as demo:
        demo.pose(0.0)
        flat = demo.markers_in_camera()
        demo.pose(0.7)  # still in the flat hold (a quarter of 3 s)
        np.testing.assert_allclose(demo.markers_in_camera(), flat, atol=1e-12)
        q_end, _ = demo.pose(3.0)
        np.testing.assert_allclose(q_end, demo.trajectory(0.0)[0], atol=1e-12)
        demo.pose(3.0 + 2.0)
        assert np.linalg.norm(demo.markers_in_camera() - flat, axis=1).min() > 0.005  # drifts
