"""Capture runs on the simulated demonstrator's images (hand_sim), with its ground truth.

Calibration protocol (as a subject would do it): hold the hand flat for a few frames, then
move the fingers through several postures, smoothly; the tracker labels the flat frames by
geometry and the motion by following the previous frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hand_sim.demonstrator import Demonstrator
from hand_skill_capture import skeleton as sk
from hand_skill_capture.capture_pipeline import JOINT_NAMES, HandCapture
from hand_skill_capture.marker_tracker import MarkerDetector, MarkerLabeller

# Table 1 of seed 003, index finger segments: metacarpal (wrist to MCP), proximal, middle,
# distal: average deviation, %
TABLE1_AVG_DEV_PCT = (0.84, 3.04, 12.70, 16.11)
INDEX_SEGMENTS = (("marker_wrist_center", "marker_index_mcp"), ("marker_index_mcp", "marker_index_pip"),
                  ("marker_index_pip", "marker_index_dip"), ("marker_index_dip", "marker_index_tip"))


def render_pose(demo: Demonstrator, q: np.ndarray):
    demo.data.qpos[demo.hand.qpos_index] = q
    mujoco.mj_kinematics(demo.model, demo.data)
    mujoco.mj_camlight(demo.model, demo.data)
    rgb, depth_mm, _ = demo.kinect.capture(demo.data)
    return rgb, depth_mm, demo.markers_in_camera()


def calibration_sequence(n_flat: int = 6, frames_per_move: int = 8) -> list[np.ndarray]:
    """Joint postures of the calibration protocol: flat, then each finger curls and opens
    in turn, the thumb swings and curls, the fingers spread; smooth moves (min-jerk)."""
    j = JOINT_NAMES.index
    moves = []
    for f in ("index", "middle", "ring", "little"):
        q = np.zeros(22)
        q[[j(f"{f}_mcp"), j(f"{f}_pip"), j(f"{f}_dip")]] = (0.9, 1.0, 0.6)
        moves += [q, np.zeros(22)]
    for thumb in ((0.9, 0.0, 0.0), (0.9, 0.7, 0.9), (0.3, 0.6, 0.9)):
        q = np.zeros(22)
        q[[j("thumb_abd"), j("thumb_mcp"), j("thumb_ip")]] = thumb
        moves.append(q)
    spread = np.zeros(22)
    spread[[j(f"{f}_abd") for f in ("index", "middle", "ring", "little")]] = (0.2, 0.1, 0.15, 0.2)
    moves += [spread, np.zeros(22)]
    out = [np.zeros(22)] * n_flat
    prev = np.zeros(22)
    for target in moves:
        for s in np.linspace(0, 1, frames_per_move + 1)[1:]:
            out.append(prev + (target - prev) * (10 * s**3 - 15 * s**4 + 6 * s**5))
        prev = target
    return out


def calibrate_on_images(demo: Demonstrator, detector: MarkerDetector | None = None,
                        n_flat: int = 6) -> HandCapture:
    detector = detector or MarkerDetector()
    labeller = MarkerLabeller()
    seq = calibration_sequence(n_flat=n_flat)
    cap = HandCapture(n_flat=n_flat, n_motion=(len(seq) - n_flat) // 2, motion_stride=2)
    k = demo.intrinsics.K
    for i, q in enumerate(seq):
        rgb, depth, _ = render_pose(demo, q)
        pts, conf = labeller.label(detector.detect(rgb, depth / 1000.0, k),
                                   cap.predicted_points(i / 30.0))
        cap.process(i / 30.0, pts, conf)
    assert cap.calibrated
    return cap


@dataclass
class GraspRun:
    truth_points: np.ndarray  # (n, 22, 3)
    points: np.ndarray
    point_confidence: np.ndarray
    truth_angles: np.ndarray  # (n, 22)
    angles: np.ndarray
    joint_confidence: np.ndarray
    seconds_per_frame: np.ndarray  # tracking + capture, per frame
    raw_points: np.ndarray  # (n, 22, 3) the labelled markers' 3-D positions, before the fit
    raw_confidence: np.ndarray  # (n, 22), 0 where unseen

    def joint_rms_deg(self, min_confidence: float | None = None) -> float:
        """RMS joint-angle error over ALL joint-frames (hidden joints as estimated), or,
        with min_confidence, over those at least that confident only."""
        err = self.angles - self.truth_angles
        if min_confidence is not None:
            err = err[self.joint_confidence >= min_confidence]
        return float(np.rad2deg(np.sqrt(np.mean(err**2))))

    def worst_joint_rms_deg(self) -> tuple[str, float]:
        """The joint with the largest RMS error over the run, and that error, deg."""
        rms = np.rad2deg(np.sqrt(np.mean((self.angles - self.truth_angles) ** 2, axis=0)))
        return JOINT_NAMES[int(np.argmax(rms))], float(rms.max())

    def observed_fraction(self, min_confidence: float = 0.3) -> float:
        """Share of joint-frames whose joint the camera saw (confidence >= this)."""
        return float(np.mean(self.joint_confidence >= min_confidence))

    def mean_point_error(self, visible_only: bool = False) -> float:
        e = np.linalg.norm(self.points - self.truth_points, axis=2)
        if visible_only:
            e = e[self.point_confidence >= 0.3]
        return float(np.mean(e))

    def index_table1(self, min_confidence: float = 0.3) -> list[dict]:
        """Seed 003 Table 1 for the index finger, from the TRACKED markers: per frame, the
        length between the raw 3-D marker positions (the labeller's output, before the
        skeleton fit, whose segment lengths are fixed by construction and so cannot show a
        tracking error), over frames where both markers of the segment were seen.

        Columns as the paper's Table 1 ("Measured lengths of the index finger segments",
        seed 003_9124894946db046b, section 5): average value; maximum and average deviation
        of the measured length from that average, mm; the average deviation in % of the
        average value (the paper has no ground truth: its 0.75 mm / 8.99 cm = 0.84 %).
        Against the demonstrator's ground truth as well: max / average |measured - true|
        (the true distance between the true markers in the same frame), mm and % of the
        mean true length, which also counts a constant bias the spread cannot see; and
        true_avg_dev_mm, the spread of the TRUE distances (the markers sit on the back of
        the fingers, 13-17 mm off the bone axis, so their distance changes as a joint flexes:
        the paper's spread then holds real geometry, not only tracking noise)."""
        return _segment_table(self.raw_points, self.raw_confidence, self.truth_points,
                              min_confidence)

    def fitted_index_segments(self) -> list[dict]:
        """The same table between the FITTED skeleton's points: a calibration check only
        (the fit holds the subject's segment lengths, so its spread is ~0 by construction)."""
        return _segment_table(self.points, self.point_confidence, self.truth_points, 0.3)


def _segment_table(points: np.ndarray, conf: np.ndarray, truth: np.ndarray,
                   min_confidence: float) -> list[dict]:
    nan = float("nan")
    rows = []
    for a, b in INDEX_SEGMENTS:
        i, j = sk.MARKERS.index(a), sk.MARKERS.index(b)
        ok = ((conf[:, i] >= min_confidence) & (conf[:, j] >= min_confidence)
              & np.all(np.isfinite(points[:, i]), axis=1) & np.all(np.isfinite(points[:, j]), axis=1))
        est = np.linalg.norm(points[ok, i] - points[ok, j], axis=1)
        true = np.linalg.norm(truth[ok, i] - truth[ok, j], axis=1)
        row = {"segment": f"{a[7:]}-{b[7:]}", "frames": int(ok.sum())}
        if ok.any():
            dev, err = np.abs(est - est.mean()), np.abs(est - true)
            true_dev = np.abs(true - true.mean())
            row.update(average_cm=float(est.mean() * 100), true_cm=float(true.mean() * 100),
                       true_avg_dev_mm=float(true_dev.mean() * 1000),
                       max_dev_mm=float(dev.max() * 1000), avg_dev_mm=float(dev.mean() * 1000),
                       avg_dev_pct=float(100 * dev.mean() / est.mean()),
                       max_err_mm=float(err.max() * 1000), avg_err_mm=float(err.mean() * 1000),
                       avg_err_pct=float(100 * err.mean() / true.mean()))
        else:
            row.update({k: nan for k in ("average_cm", "true_cm", "true_avg_dev_mm", "max_dev_mm",
                                         "avg_dev_mm", "avg_dev_pct", "max_err_mm", "avg_err_mm",
                                         "avg_err_pct")})
        rows.append(row)
    return rows


def run_grasp(demo: Demonstrator, capture: HandCapture, rate: float = 30.0, stride: int = 1,
              detector: MarkerDetector | None = None, duration: float | None = None,
              perturb=None) -> GraspRun:
    """perturb(points, conf) -> points: a defect injected into the tracked markers before
    the capture sees them (tests prove the Table 1 check catches a tracking error)."""
    import time
    detector = detector or MarkerDetector()
    labeller = MarkerLabeller()
    k = demo.intrinsics.K
    duration = demo.trajectory.period if duration is None else duration
    rows = []
    for n in range(0, int(duration * rate), stride):
        t = n / rate
        frame = demo.frame(t)
        t0 = time.perf_counter()
        predicted = capture.predicted_points(t + 10.0)
        pts, conf = labeller.label(detector.detect(frame.rgb, frame.depth_mm / 1000.0, k),
                                   predicted)
        if perturb is not None:
            pts = perturb(pts, conf)
        raw, raw_conf = pts.copy(), conf.copy()
        out = capture.process(t + 10.0, pts, conf)
        dt = time.perf_counter() - t0
        if out is None:
            continue
        rows.append((frame.markers, out.points, out.point_confidence, frame.joint_positions,
                     out.angles, out.joint_confidence, dt, raw, raw_conf))
    if not rows:
        raise RuntimeError("the capture never started: no frame showed 3 palm markers")
    cols = list(zip(*rows))
    return GraspRun(*(np.array(c) for c in cols))
