"""The whole capture core on the simulated demonstrator's RGB-D images, against its ground
truth (hand_sim: the human22 hand at 0.75 m, Kinect v1 depth noise), every seed grasp.

The subject is calibrated from images first (flat hand, then finger motion), as a user
would; then each grasp runs at 30 Hz through marker detection, labelling, skeleton fit,
filtering. Measured (loaded 2-core machine) and asserted below. The markers are worn on
the back of the hand and the camera looks at it; curled fingers still hide some (the
ring and little fingers in the lateral grasp, the fingertips round the bottle): joint
errors are scored over ALL joint-frames (hidden joints as the capture estimates them;
the share seen is printed), point errors for all 22 points and for the seen ones.
"""

import numpy as np
import pytest

import demonstrator_capture as dc
from hand_sim.demonstrator import Demonstrator
from hand_skill_capture import skeleton as sk
from hand_skill_capture.capture_pipeline import HandCapture

# seed 003 Table 1, index finger, average deviation %: metacarpal, proximal, middle, distal
# (and mm: 0.75, 1.32, 3.45, 3.90)
SEGMENTS = ("wrist_center-index_mcp", "index_mcp-index_pip", "index_pip-index_dip",
            "index_dip-index_tip")
PAPER_PCT = dict(zip(SEGMENTS, dc.TABLE1_AVG_DEV_PCT))
PAPER_MM = dict(zip(SEGMENTS, (0.75, 1.32, 3.45, 3.90)))
# the goal: 5 deg RMS over ALL joint-frames (hidden joints as estimated; lateral
# measured 4.8: its ring and little fingers curl out of sight, their PIP/DIP estimated
# from the coupling learned while they were seen)
JOINT_RMS_LIMIT = {"cylindrical": 5.0, "top": 5.0, "power": 5.0, "pinch": 5.0,
                   "precision": 5.0, "lateral": 5.0}


@pytest.fixture(scope="module")
def subject():
    with Demonstrator("open_close") as demo:
        cap = dc.calibrate_on_images(demo)
        _, _, truth = dc.render_pose(demo, np.zeros(22))
    # the subject's index: seed 003 Table 1's proximal and middle phalanges (4.34, 2.71 cm,
    # the human22 model's; the knuckle marker stands 4.5 mm higher than the PIP's, 0.2 mm
    # on the distance), and DIP to the nail marker (on the nail, not at the very tip):
    # the true distances between the markers of the flat hand
    chain = [truth[sk.MARKERS.index(m)] for m in sk.marker_chain("index")]
    true_lengths = np.linalg.norm(np.diff(chain, axis=0), axis=1)
    np.testing.assert_allclose(true_lengths[:2], [0.0434, 0.0271], atol=3e-4)
    np.testing.assert_allclose(cap.skeleton.fingers["index"].lengths, true_lengths,
                               atol=0.0015)
    return cap.skeleton


@pytest.mark.parametrize("grasp", list(JOINT_RMS_LIMIT))
def test_grasp_against_ground_truth(subject, grasp):
    with Demonstrator(grasp, loop=False) as demo:
        run = dc.run_grasp(demo, HandCapture(subject))
    assert len(run.angles) >= 100
    assert run.observed_fraction() > 0.4
    rms, rms_seen = run.joint_rms_deg(), run.joint_rms_deg(min_confidence=0.3)
    seen_err, all_err = run.mean_point_error(visible_only=True), run.mean_point_error()
    worst = run.worst_joint_rms_deg()
    print(f"{grasp}: joint RMS {rms:.2f} deg over all joint-frames ({rms_seen:.2f} over the "
          f"{100 * run.observed_fraction():.0f} % seen; worst {worst[0]} {worst[1]:.1f}); "
          f"mean 3-D error {1000 * seen_err:.1f} mm seen, {1000 * all_err:.1f} mm all 22")
    assert rms < JOINT_RMS_LIMIT[grasp]
    assert seen_err < 0.010 and all_err < 0.020
    # Table 1 from the TRACKED markers (before the skeleton fit), frames where both ends
    # were seen. The paper (no ground truth) scores the deviation from the mean measured
    # length, which stands in for the constant true length; with the true length in each
    # frame known, we score |measured - true| against the paper's % (stricter: a bias
    # counts too), and check the paper's spread-about-the-mean against the spread the true
    # marker distances have themselves (they change with flexion), within the paper's mm.
    for row in run.index_table1():
        print("   ", {k: round(v, 2) if isinstance(v, float) else v for k, v in row.items()})
        assert row["frames"] >= 30, row  # top grasp: the curled middle segment in 54 of 107
        assert row["avg_err_pct"] < PAPER_PCT[row["segment"]], row
        assert abs(row["avg_dev_mm"] - row["true_avg_dev_mm"]) < PAPER_MM[row["segment"]], row
    print("    fitted skeleton (segment lengths fixed by the fit, a calibration check only):",
          [round(r["avg_err_pct"], 2) for r in run.fitted_index_segments()])


def test_table1_catches_a_noisy_distal_marker(subject):
    """The Table 1 check is not circular: 5 mm (per axis, Gaussian) of tracking noise on
    the raw index-nail marker lifts the distal row past the paper's 16.11 %, while the
    fitted skeleton's distal length (fixed by the fit) does not move at all."""
    rng = np.random.default_rng(0)
    tip = sk.MARKERS.index("marker_index_tip")

    def noisy_tip(points: np.ndarray, conf: np.ndarray) -> np.ndarray:
        points = points.copy()
        points[tip] += rng.normal(0.0, 0.005, 3)
        return points

    with Demonstrator("cylindrical", loop=False) as demo:
        clean = dc.run_grasp(demo, HandCapture(subject))
    with Demonstrator("cylindrical", loop=False) as demo:
        noisy = dc.run_grasp(demo, HandCapture(subject), perturb=noisy_tip)
    distal_clean, distal = clean.index_table1()[3], noisy.index_table1()[3]
    print("distal row clean", distal_clean, "\nwith 5 mm tip noise", distal)
    assert distal_clean["avg_err_pct"] < PAPER_PCT["index_dip-index_tip"]
    assert distal["avg_err_pct"] > PAPER_PCT["index_dip-index_tip"]
    assert distal["max_err_mm"] > 10.0
    # the old, fitted-point table is blind to it
    assert (noisy.fitted_index_segments()[3]["avg_err_pct"]
            == pytest.approx(clean.fitted_index_segments()[3]["avg_err_pct"], abs=0.05))


def test_open_hand_markers_detected_labelled_and_placed():
    """All 22 markers of a flat hand: found, named by geometry alone (no prediction), and
    their 3-D centres within 2 mm of the truth on average (measured 0.8 mm)."""
    from hand_skill_capture.marker_tracker import MarkerDetector, MarkerLabeller
    with Demonstrator("open_close") as demo:
        rgb, depth, truth = dc.render_pose(demo, np.zeros(22))
        k = demo.intrinsics.K
    points, conf = MarkerLabeller().label(MarkerDetector().detect(rgb, depth / 1000.0, k))
    assert np.all(conf > 0)
    err = np.linalg.norm(points - truth, axis=1)
    assert err.mean() < 0.002 and err.max() < 0.005


def test_a_large_blob_of_a_marker_colour_is_not_a_marker():
    """The prehensile grasp's orange-red ball has the wrist markers' hue: it is refused by
    its size, so the wrist is still labelled."""
    from hand_skill_capture.marker_tracker import MarkerDetector
    with Demonstrator("prehensile", loop=False) as demo:
        f = demo.frame(0.0)
        blobs = MarkerDetector().detect(f.rgb, f.depth_mm / 1000.0, demo.intrinsics.K)
    assert len([b for b in blobs if b.cls == "wrist"]) == 3
