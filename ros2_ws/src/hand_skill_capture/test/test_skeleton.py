"""Skeleton calibration and fit against MuJoCo forward kinematics of the human hand."""

import numpy as np
import pytest
import synthetic_hand as sh

from hand_skill_capture import skeleton as sk

# seed 003 Table 1: the measured human index finger (proximal, middle, distal), m; the
# human22 model is built with them. The tip marker is worn on the nail, half the
# fingertip's rounding (3.5 mm) short of the tip, so the last segment the skeleton
# measures is DIP to nail marker.
INDEX_TABLE1 = np.array([0.0434, 0.0271, 0.0242])
INDEX_MARKER_SEGMENTS = INDEX_TABLE1 - [0.0, 0.0, 0.0035]
# Markers worn on the back sit 12-14 mm off the bone axis (palm-side sites: 7-9 mm) and the
# nail marker leaves the DIP a shorter lever: a millimetre of calibration error tilts a
# distal joint ~1.5 times as much as with the palm-side points these bounds were set for
# (measured: noise-free worst 3.7 deg, little_dip).
LEVER = 1.5


def test_names_match_the_human_model():
    assert tuple(sh.HAND.marker_names) == sk.MARKERS
    assert tuple(sh.HAND.joint_names[:19]) == sk.FINGER_JOINTS
    assert tuple(sh.HAND.joint_names[19:]) == sk.WRIST_JOINTS
    assert len(sk.SEED_JOINTS) == 14 and len(sk.MARKERS) == 22


def test_calibration_measures_the_subject(subject):
    np.testing.assert_allclose(subject.fingers["index"].lengths, INDEX_MARKER_SEGMENTS,
                               atol=0.001)
    # skin offsets: on the back, the model's link radii 9 / 8 / 7 mm plus the 5 mm ball;
    # the knuckle's stands on the back of the palm (12.5 mm half thickness)
    np.testing.assert_allclose(subject.fingers["index"].skin, [-0.0175, -0.013, -0.012],
                               atol=0.0015)
    thumb = subject.fingers["thumb"]
    np.testing.assert_allclose(thumb.lengths, [0.035, 0.029 - 0.0035], atol=0.0015)


def test_noise_free_fit_recovers_the_angles(subject):
    rng = np.random.default_rng(3)
    fitter = sk.SkeletonFitter(subject)
    worst = 0.0
    for _ in range(8):
        q = sh.random_pose(rng)
        fit = fitter.fit(sh.markers(q), np.ones(22))
        worst = max(worst, np.max(np.abs(fit.angles - q[:19])), np.max(np.abs(fit.wrist - q[19:])))
    assert np.rad2deg(worst) < 2.5 * LEVER


def test_chain_corrects_noisy_distal_points(subject):
    """Seed 003: distal points are the noisy ones. The fitted tips and distal joints are
    closer to the truth than the measured ones, and the angles stay within a few degrees."""
    rng = np.random.default_rng(4)
    fitter = sk.SkeletonFitter(subject)
    distal = [sk.MARKERS.index(m) for m in sk.MARKERS if m.endswith(("_tip", "_dip", "_ip"))]
    noise = np.full((22, 1), 0.001)
    noise[distal] = 0.004
    raw_err, fit_err, ang_err = [], [], []
    for _ in range(12):
        q = sh.random_pose(rng)
        truth = sh.markers(q)
        seen = truth + rng.normal(0, 1, truth.shape) * noise
        fit = fitter.fit(seen, np.ones(22))
        raw_err.append(np.linalg.norm(seen - truth, axis=1)[distal])
        fit_err.append(np.linalg.norm(fit.points - truth, axis=1)[distal])
        ang_err.append(fit.angles - q[:19])
    assert np.mean(fit_err) < 0.75 * np.mean(raw_err)
    assert np.rad2deg(np.sqrt(np.mean(np.square(ang_err)))) < 8.0 * LEVER


def test_missing_markers_drop_out(subject):
    rng = np.random.default_rng(5)
    q = sh.random_pose(rng)
    seen = sh.markers(q)
    conf = np.ones(22)
    hidden = [sk.MARKERS.index("marker_index_tip"), sk.MARKERS.index("marker_ring_pip")]
    seen[hidden] += 0.5  # garbage where the confidence is zero must not matter
    conf[hidden] = 0.0
    fit = sk.SkeletonFitter(subject).fit(seen, conf)
    err = np.rad2deg(np.abs(fit.angles - q[:19]))
    # without its tip the index DIP is seen only through the 7 mm skin offset of its marker
    weak = sk.FINGER_JOINTS.index("index_dip")
    assert err[weak] < 10.0
    assert np.delete(err, weak).max() < 3.0 * LEVER


def test_a_wild_marker_moves_only_its_own_finger(subject):
    """A single mislabelled point 3 cm off (full confidence) must not drag the hand."""
    rng = np.random.default_rng(6)
    q = sh.random_pose(rng)
    seen = sh.markers(q)
    seen[sk.MARKERS.index("marker_middle_tip")] += [0.03, 0.0, 0.0]
    fit = sk.SkeletonFitter(subject).fit(seen, np.ones(22))
    others = [i for i, n in enumerate(sk.FINGER_JOINTS) if not n.startswith("middle")]
    assert np.rad2deg(np.max(np.abs(fit.angles[others] - q[others]))) < 4.0


def test_wrist_orientation(subject):
    q = np.zeros(22)
    q[19:] = [0.4, -0.2, 0.6]  # roll, yaw, pitch
    fit = sk.SkeletonFitter(subject).fit(sh.markers(q), np.ones(22))
    np.testing.assert_allclose(fit.wrist, q[19:], atol=np.deg2rad(3.0))


def test_yaml_round_trip(subject, tmp_path):
    subject.to_yaml(tmp_path / "s.yaml")
    back = sk.HandSkeleton.from_yaml(tmp_path / "s.yaml")
    x = np.r_[0.1, 0.2, 0.3, 0.0, 0.0, 0.7, np.full(19, 0.3)]
    np.testing.assert_allclose(back.points(x), subject.points(x), atol=1e-12)


def test_calibration_without_a_marker_is_refused():
    rng = np.random.default_rng(8)
    flat, motion = sh.calibration_frames(rng, n_flat=2, n_motion=2)
    conf = np.ones(flat.shape[:2])
    conf[:, 0] = 0
    with pytest.raises(ValueError, match="marker_thumb_tip"):
        sk.calibrate(flat, motion, flat_confidence=conf)


def test_bad_skeleton_file_is_a_clear_error(tmp_path):
    (tmp_path / "s.yaml").write_text("wrist: [1, 2]\n")
    with pytest.raises(ValueError, match="not a hand skeleton file"):
        sk.HandSkeleton.from_yaml(tmp_path / "s.yaml")


def test_an_unreachable_marker_is_down_weighted(subject):
    """A point 10 cm off (a blob of the wrong thing, full confidence) cannot be reached by
    its finger: the robust loss keeps the palm and the other fingers where their markers
    are (with plain least squares they move 5-14 deg)."""
    rng = np.random.default_rng(6)
    others = [i for i, n in enumerate(sk.FINGER_JOINTS) if not n.startswith("middle")]
    for _ in range(5):
        q = sh.random_pose(rng)
        seen = sh.markers(q)
        seen[sk.MARKERS.index("marker_middle_tip")] += [0.0, 0.10, 0.0]
        fit = sk.SkeletonFitter(subject).fit(seen, np.ones(22))
        assert np.rad2deg(np.max(np.abs(fit.angles[others] - q[others]))) < 9.0  # measured 8.2 (index_abd, one pose): the palm turns a little
