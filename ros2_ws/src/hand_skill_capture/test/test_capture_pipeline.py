"""The capture core over a grasp: MuJoCo truth, noisy markers, occlusion."""

import numpy as np
import pytest
import synthetic_hand as sh

from hand_skill_capture import skeleton as sk
from hand_skill_capture.capture_pipeline import JOINT_NAMES, HandCapture, joint_confidence

RATE = 30.0


def grasp(t: np.ndarray) -> np.ndarray:
    """A cylindrical closure in 0.8 s (min-jerk), fingers then thumb wrap, wrist still."""
    final = np.zeros(22)
    for f in ("index", "middle", "ring", "little"):
        final[JOINT_NAMES.index(f"{f}_mcp")] = 1.0
        final[JOINT_NAMES.index(f"{f}_pip")] = 1.2
        final[JOINT_NAMES.index(f"{f}_dip")] = 0.7
    final[JOINT_NAMES.index("thumb_abd")] = 0.8
    final[JOINT_NAMES.index("thumb_mcp")] = 0.5
    final[JOINT_NAMES.index("thumb_ip")] = 0.6
    final[JOINT_NAMES.index("wrist_pitch")] = 0.2
    s = np.clip((t - 0.3) / 0.8, 0, 1)[:, None]
    return final * (10 * s**3 - 15 * s**4 + 6 * s**5)


def run(capture: HandCapture, q: np.ndarray, noise: float, hide=None, seed: int = 0):
    rng = np.random.default_rng(seed)
    out, conf = [], []
    for i, qi in enumerate(q):
        pts = sh.markers(qi) + rng.normal(0, noise, (22, 3))
        c = np.ones(22)
        if hide is not None and hide[0] <= i < hide[1]:
            c[hide[2]] = 0.0
            pts[hide[2]] = np.nan
        frame = capture.process(i / RATE, pts, c)
        out.append(frame.angles)
        conf.append(frame.joint_confidence)
    return np.array(out), np.array(conf)


def test_grasp_joint_rms_under_5_deg(subject):
    t = np.arange(45) / RATE
    q = grasp(t)
    est, _ = run(HandCapture(subject), q, noise=0.0015)
    rms = np.rad2deg(np.sqrt(np.mean((est - q) ** 2)))
    assert rms < 5.0


def test_occluded_finger_for_10_frames_never_jumps(subject):
    """The index finger's pip, dip and tip markers vanish for 10 frames mid-closure."""
    t = np.arange(45) / RATE
    q = grasp(t)
    hidden = [sk.MARKERS.index(m) for m in ("marker_index_pip", "marker_index_dip",
                                            "marker_index_tip")]
    est, conf = run(HandCapture(subject), q, noise=0.0015, hide=(15, 25, hidden))
    # a jump: the estimate's frame-to-frame change beyond the hand's own
    jump = np.abs(np.diff(est, axis=0) - np.diff(q, axis=0))
    assert np.rad2deg(jump.max()) < 10.0
    idx = [JOINT_NAMES.index(n) for n in ("index_abd", "index_mcp", "index_pip", "index_dip")]
    assert np.rad2deg(np.max(np.abs(np.diff(est[20:35, idx], axis=0)))) < 10.0  # re-acquired
    assert np.all(conf[24, idx] < 0.5) and np.all(conf[14, idx] == 1.0)
    assert np.rad2deg(np.max(np.abs(est[-1] - q[-1]))) < 6.0  # recovered by the end


def test_calibration_phase_then_tracking():
    rng = np.random.default_rng(11)
    cap = HandCapture(n_flat=5, n_motion=20, motion_stride=1)
    for i in range(5):
        assert cap.process(i / RATE, sh.markers(np.zeros(22)) + rng.normal(0, 1e-3, (22, 3)),
                           np.ones(22)) is None
    for i in range(20):
        assert cap.process((5 + i) / RATE, sh.markers(sh.random_pose(rng)), np.ones(22)) is None
    assert cap.calibrated
    # seed 003 Table 1's index phalanges; the last segment ends at the nail marker
    np.testing.assert_allclose(cap.skeleton.fingers["index"].lengths, [0.0434, 0.0271, 0.0207],
                               atol=0.0015)
    frame = cap.process(1.0, sh.markers(np.zeros(22)), np.ones(22))
    assert frame is not None and np.rad2deg(np.max(np.abs(frame.angles))) < 5.0


def test_joint_confidence_follows_the_markers():
    c = np.ones(22)
    c[sk.MARKERS.index("marker_ring_tip")] = 0
    jc = joint_confidence(c)
    assert jc[JOINT_NAMES.index("ring_dip")] == 0
    assert jc[JOINT_NAMES.index("ring_pip")] == 1


@pytest.mark.parametrize("kwargs", [{"n_flat": 0}, {"n_motion": 0}, {"n_flat": 0, "n_motion": 0},
                                    {"motion_stride": 0}, {"n_flat": 2.5}])
def test_frame_counts_below_one_are_refused(kwargs):
    with pytest.raises(ValueError, match="must be a whole number >= 1"):
        HandCapture(None, **kwargs)


def test_frames_before_any_skeleton_give_nothing_not_a_crash():
    capture = HandCapture(None, n_flat=3, n_motion=3)
    nothing = np.full((sk.N_MARKERS, 3), np.nan)
    for i in range(5):  # no markers at all: the flat window never fills with a hand
        assert capture.process(i / 30, nothing, np.zeros(sk.N_MARKERS)) is None
    assert capture.predicted_points(1.0) is None and not capture.calibrated
