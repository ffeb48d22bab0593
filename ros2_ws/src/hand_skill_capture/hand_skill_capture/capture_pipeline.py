"""From labelled 3-D marker points to human joint angles, frame by frame.

Calibration phase first (seed 003 section 5 measures the subject's segment lengths): the
subject holds the hand flat for `n_flat` frames, then opens and closes it for `n_motion`
frames; the skeleton is fitted to those frames once and held fixed. After that every
frame is a skeleton fit (warm-started from the prediction) and the joint filter.

Calibration never fails on input: while the flat frames collected so far do not show all
22 markers (a grasp, an occluded or turned hand), the oldest flat frame is dropped and
collection goes on; a failed fit restarts the calibration. `calibration_problem` says why
the calibration is waiting (None when it is not), for the caller to report.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import skeleton as sk
from .temporal import JointFilter

JOINT_NAMES = sk.FINGER_JOINTS + sk.WRIST_JOINTS  # the human model's 22 joints
_PALM = np.r_[[sk.MARKERS.index(m) for m in sk.WRIST_MARKERS],
              [sk.MARKERS.index(f"marker_{f}_mcp") for f in sk.FINGERS]]


def tracking_confidence(marker_confidence: np.ndarray, residual: np.ndarray,
                        scale: float = 0.005, min_seen: int = 6) -> float:
    """Whether the estimate is an estimate or garbage, [0, 1]: the palm markers seen (the
    palm anchors every finger), times the skeleton's agreement with the markers seen
    (median residual against `scale`, m), zero below `min_seen` markers."""
    c = np.asarray(marker_confidence, float)
    seen = c > 0
    if np.count_nonzero(seen) < min_seen:
        return 0.0
    palm = float(np.mean(c[_PALM]))
    agreement = 1.0 / (1.0 + (float(np.median(np.asarray(residual)[seen])) / scale) ** 2)
    return palm * agreement


def joint_confidence(marker_confidence: np.ndarray) -> np.ndarray:
    """Per joint (22, JOINT_NAMES order): a joint is measured when the segment after it is
    seen at both ends (MCP and side swing: the MCP and PIP markers; PIP: PIP and DIP; DIP:
    DIP and tip); the wrist by the palm markers."""
    c = np.asarray(marker_confidence, float)
    out = []
    for f in sk.FINGERS:
        chain = c[[sk.MARKERS.index(m) for m in sk.marker_chain(f)]]
        seg = np.minimum(chain[:-1], chain[1:])
        out += [seg[0]] + list(seg)
    return np.r_[out, np.full(3, c[_PALM].mean())]


# The flat pose of the calibration defines every joint angle as zero: a hand bent more
# than this, or moving more than that over the flat frames, is refused (chosen: a
# relaxed "flat" hand still bends each finger ~10 deg; a grasp bends it 60 deg or more).
FLAT_MAX_BEND_DEG = 25.0
FLAT_MAX_MOTION_M = 0.008


def flat_pose_problem(points: np.ndarray, confidence: np.ndarray) -> str | None:
    """Why frames (n, 22, 3) do not show a flat, open, still hand, or None if they do:
    each finger (not the thumb) must point on from its knuckle the way the palm points
    (wrist centre to knuckle) and run straight to its tip; no marker may move more than
    FLAT_MAX_MOTION_M across the frames."""
    points = np.asarray(points, float)
    c = np.asarray(confidence, float)
    ref = np.array([np.median(points[c[:, i] > 0, i], axis=0) for i in range(sk.N_MARKERS)])
    motion = max((float(np.max(np.linalg.norm(points[c[:, i] > 0, i] - ref[i], axis=1)))
                  for i in range(sk.N_MARKERS)), default=0.0)
    if motion > FLAT_MAX_MOTION_M:
        return (f"the hand moved {1000 * motion:.0f} mm during the flat frames (hold it "
                f"still, within {1000 * FLAT_MAX_MOTION_M:.0f} mm)")
    wrist = ref[sk.MARKERS.index("marker_wrist_center")]
    bent = {}
    for f in sk.FINGERS[1:]:
        chain = ref[[sk.MARKERS.index(m) for m in sk.marker_chain(f)]]
        palm_dir = chain[0] - wrist
        worst = 0.0
        for a, b in zip(np.r_[[palm_dir], np.diff(chain, axis=0)[:-1]], np.diff(chain, axis=0)):
            cos = a @ b / (np.linalg.norm(a) * np.linalg.norm(b) + 1e-12)
            worst = max(worst, float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))))
        if worst > FLAT_MAX_BEND_DEG:
            bent[f] = worst
    if bent:
        return ("the fingers are not straight and open: " + ", ".join(
            f"{f} bent {b:.0f} deg" for f, b in bent.items())
            + f" (each joint within {FLAT_MAX_BEND_DEG:.0f} deg of straight)")
    return None


@dataclass
class CaptureFrame:
    stamp: float
    points: np.ndarray  # (22, 3) skeleton points, camera frame, m
    point_confidence: np.ndarray  # (22,)
    angles: np.ndarray  # (22,) JOINT_NAMES order, rad
    joint_confidence: np.ndarray  # (22,)
    palm_state: np.ndarray  # (6,) palm rotation vector and position, camera frame
    # how far the whole estimate can be trusted, [0, 1]: the palm markers it is anchored on
    # and how well the skeleton fits the markers seen (`tracking_confidence`); hidden
    # fingers predicted from the seen ones lower their joints' confidence, not this
    tracking_confidence: float = 1.0


class HandCapture:
    """Calibrate, then fit and filter every frame. `process` returns None while calibrating."""

    def __init__(self, skeleton: sk.HandSkeleton | None = None, n_flat: int = 15,
                 n_motion: int = 60, motion_stride: int = 2, min_cutoff: float = 1.5,
                 beta: float = 0.3) -> None:
        for what, n in (("n_flat", n_flat), ("n_motion", n_motion),
                        ("motion_stride", motion_stride)):
            if int(n) != n or n < 1:
                raise ValueError(f"{what} must be a whole number >= 1, got {n!r}")
        self.skeleton = skeleton
        self.n_flat, self.n_motion, self.motion_stride = n_flat, n_motion, motion_stride
        self._flat: list[tuple[np.ndarray, np.ndarray]] = []
        self._motion: list[tuple[np.ndarray, np.ndarray]] = []
        self._seen = 0
        self.calibration_problem: str | None = None  # why calibration is waiting, if it is
        self.flat_markers_seen = 0  # of the 22, in the current flat frames
        self.calibration_restarts = 0
        self._cutoff = (min_cutoff, beta)
        self._state: np.ndarray | None = None
        self._tracking: sk.HandSkeleton | None = None
        self._tracker_fitter: sk.SkeletonFitter | None = None
        self.fitter = None
        if skeleton is not None:
            self._track_with(skeleton)
            self.fitter = self._tracker_fitter
        else:
            self.filter = JointFilter(len(JOINT_NAMES), min_cutoff=min_cutoff, beta=beta)

    @property
    def calibrated(self) -> bool:
        return self.fitter is not None

    @property
    def calibration_progress(self) -> float:
        if self.calibrated:
            return 1.0
        return (len(self._flat) + len(self._motion)) / (self.n_flat + self.n_motion)

    def _collect(self, stamp: float, points: np.ndarray, conf: np.ndarray) -> None:
        """Calibration: flat frames, then motion frames tracked with a flat-pose skeleton
        (its predictions label the moving markers), then one bundle adjustment."""
        if len(self._flat) < self.n_flat:
            self._flat.append((np.nan_to_num(points), conf))
            fc = np.array([c for _, c in self._flat])
            seen = (fc > 0).any(axis=0)
            self.flat_markers_seen = int(np.count_nonzero(seen))
            if len(self._flat) < self.n_flat:
                return
            if not seen.all():  # not a flat, open hand (yet): slide the window, wait
                missing = [sk.MARKERS[i] for i in np.flatnonzero(~seen)]
                self.calibration_problem = (
                    "calibration needs a flat, open hand facing the camera: "
                    f"{self.flat_markers_seen} of {sk.N_MARKERS} markers seen in the last "
                    f"{self.n_flat} frames (missing: {', '.join(missing)})")
                del self._flat[0]
                return
            fp = np.array([p for p, _ in self._flat])
            problem = flat_pose_problem(fp, fc)
            if problem:  # all seen, but not flat and still: a grasp, a moving hand
                self.calibration_problem = (
                    f"calibration needs a flat, open hand facing the camera: {problem}")
                del self._flat[0]
                return
            try:
                self._preliminary = sk.calibrate(fp, np.zeros((0, sk.N_MARKERS, 3)), fc)
            except (ValueError, np.linalg.LinAlgError, FloatingPointError) as exc:
                self._restart(f"calibration of the flat pose failed ({exc})")
                return
            self.calibration_problem = None
            self._track_with(self._preliminary)
            return
        self._seen += 1
        fit = self._track(stamp, points, conf)
        if fit is not None and self._seen % self.motion_stride == 0:
            self._motion.append((np.nan_to_num(points), conf, fit[1]))
        if len(self._motion) >= self.n_motion:
            fp, fc = map(np.array, zip(*self._flat))
            mp, mc, ms = map(np.array, zip(*self._motion))
            try:
                skeleton = sk.calibrate(fp, mp, fc, mc, motion_states=ms)
            except (ValueError, np.linalg.LinAlgError, FloatingPointError) as exc:
                self._restart(f"calibration over the finger motion failed ({exc})")
                return
            self.skeleton = skeleton
            self.calibration_problem = None
            self._track_with(self.skeleton)
            self.fitter = sk.SkeletonFitter(self.skeleton)

    def _restart(self, reason: str) -> None:
        """Drop every calibration frame and start again from the flat pose."""
        self.calibration_restarts += 1
        self.calibration_problem = (f"{reason}; calibration restarted: hold a flat, open "
                                    "hand facing the camera, then move the fingers slowly")
        self._flat, self._motion, self._seen = [], [], 0
        self.flat_markers_seen = 0
        self._tracking = self._tracker_fitter = None
        self._state = None

    def _track_with(self, skeleton: sk.HandSkeleton) -> None:
        self._tracking = skeleton
        self._tracker_fitter = sk.SkeletonFitter(skeleton)
        self.ratios = sk.CouplingRatios()
        self.filter = JointFilter(len(JOINT_NAMES), min_cutoff=self._cutoff[0],
                                  beta=self._cutoff[1])
        self._state = None

    def predicted_points(self, stamp: float) -> np.ndarray | None:
        """Where the 22 markers are expected at `stamp` (camera frame), for labelling."""
        if self._tracking is None or self._state is None:
            return None
        predicted = self.filter.predict(stamp)
        state = self._state.copy()
        if predicted is not None:
            lo, hi = sk.angle_bounds()
            state[6:] = np.clip(predicted[:sk.N_ANGLES], lo, hi)
        return self._tracking.points(state)

    def process(self, stamp: float, points: np.ndarray, confidence: np.ndarray
                ) -> CaptureFrame | None:
        """One frame of labelled points (22, 3) (NaN or confidence 0 where unseen)."""
        points = np.asarray(points, dtype=float).reshape(sk.N_MARKERS, 3)
        conf = np.clip(np.nan_to_num(np.asarray(confidence, dtype=float)), 0.0, 1.0)
        conf = np.where(np.isfinite(points).all(axis=1), conf, 0.0)
        if self.fitter is None:
            self._collect(stamp, points, conf)
            return None
        out = self._track(stamp, points, conf)
        return out[0] if out is not None else None

    def _track(self, stamp: float, points: np.ndarray, conf: np.ndarray
               ) -> tuple[CaptureFrame, np.ndarray] | None:
        fitter, skeleton = self._tracker_fitter, self._tracking
        if fitter is None or skeleton is None:
            return None  # no skeleton to track with yet (calibration restarted)
        if np.count_nonzero(conf[_PALM] > 0) < 3 and self._state is None:
            return None  # nothing to anchor the first fit on
        predicted = self.filter.predict(stamp)
        clean = np.nan_to_num(points)
        if self._state is None:
            try:
                x0 = fitter.initial_state(clean, conf)
            except ValueError:  # fewer than 3 of the palm markers it anchors on
                return None
            prior = x0
        else:
            x0 = self._state.copy()
            prior = x0.copy()
            if predicted is not None:
                lo, hi = sk.angle_bounds()
                prior[6:] = np.clip(predicted[:sk.N_ANGLES], lo, hi)
                x0[6:] = prior[6:]
        jconf = joint_confidence(conf)
        fit = fitter.fit(clean, conf, x0=x0, prior=prior, joint_confidence=jconf,
                         ratios=self.ratios)
        self.ratios.update(fit.angles, jconf)
        measured = np.r_[fit.angles, fit.wrist]
        seen = jconf >= self.filter.seen_threshold
        angles, jconf = self.filter.update(stamp, measured, jconf)
        self._state = fit.state
        # points: this frame's fit where its joints are seen (the chain-corrected markers,
        # no filter lag: a marker 13 mm off the bone axis moves 1 mm per 4 deg of lag),
        # the filtered estimate where they are not
        state = np.r_[fit.state[:6], np.where(seen[:sk.N_ANGLES], fit.angles,
                                              angles[:sk.N_ANGLES])]
        pts = skeleton.points(state)
        pconf = np.where(conf > 0, conf, self._hidden_point_confidence(jconf))
        quality = tracking_confidence(conf, fit.residual)
        return (CaptureFrame(stamp, pts, pconf, angles, jconf, fit.state[:6].copy(), quality),
                fit.state)

    @staticmethod
    def _hidden_point_confidence(jconf: np.ndarray) -> np.ndarray:
        """A hidden point is as certain as the least certain joint that places it."""
        out = np.full(sk.N_MARKERS, jconf[-1])
        k = 0
        for f in sk.FINGERS:
            n = 1 + len(sk.FLEX_JOINTS[f])
            fj = jconf[k:k + n]
            for i, m in enumerate(sk.marker_chain(f)):
                out[sk.MARKERS.index(m)] = fj[:i + 2].min() if i + 2 <= n else fj.min()
            k += n
        return out
