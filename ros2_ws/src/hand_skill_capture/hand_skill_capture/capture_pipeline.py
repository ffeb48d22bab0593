"""From labelled 3-D marker points to human joint angles, frame by frame.

Calibration phase first (seed 003 section 5 measures the subject's segment lengths): the
subject holds the hand flat for `n_flat` frames, then opens and closes it for `n_motion`
frames; the skeleton is fitted to those frames once and held fixed. After that every
frame is a skeleton fit (warm-started from the prediction) and the joint filter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import skeleton as sk
from .temporal import JointFilter

JOINT_NAMES = sk.FINGER_JOINTS + sk.WRIST_JOINTS  # the human model's 22 joints
_PALM = np.r_[[sk.MARKERS.index(m) for m in sk.WRIST_MARKERS],
              [sk.MARKERS.index(f"marker_{f}_mcp") for f in sk.FINGERS]]


def joint_confidence(marker_confidence: np.ndarray) -> np.ndarray:
    """Per joint (22, JOINT_NAMES order): a joint is seen when a marker beyond it is."""
    c = np.asarray(marker_confidence, float)
    out = []
    for f in sk.FINGERS:
        chain = c[[sk.MARKERS.index(m) for m in sk.marker_chain(f)]]
        n_flex = len(sk.FLEX_JOINTS[f])
        out.append(chain[1:].max())  # abd
        out += [chain[max(k, 1):].max() for k in range(1, n_flex + 1)]
    return np.r_[out, np.full(3, c[_PALM].mean())]


@dataclass
class CaptureFrame:
    stamp: float
    points: np.ndarray  # (22, 3) skeleton points, camera frame, m
    point_confidence: np.ndarray  # (22,)
    angles: np.ndarray  # (22,) JOINT_NAMES order, rad
    joint_confidence: np.ndarray  # (22,)
    palm_state: np.ndarray  # (6,) palm rotation vector and position, camera frame


class HandCapture:
    """Calibrate, then fit and filter every frame. `process` returns None while calibrating."""

    def __init__(self, skeleton: sk.HandSkeleton | None = None, n_flat: int = 15,
                 n_motion: int = 60, motion_stride: int = 2, min_cutoff: float = 1.5,
                 beta: float = 0.3) -> None:
        self.skeleton = skeleton
        self.n_flat, self.n_motion, self.motion_stride = n_flat, n_motion, motion_stride
        self._flat: list[tuple[np.ndarray, np.ndarray]] = []
        self._motion: list[tuple[np.ndarray, np.ndarray]] = []
        self._seen = 0
        self.filter = JointFilter(len(JOINT_NAMES), min_cutoff=min_cutoff, beta=beta)
        self.fitter = sk.SkeletonFitter(skeleton) if skeleton is not None else None
        self._state: np.ndarray | None = None

    @property
    def calibrated(self) -> bool:
        return self.fitter is not None

    @property
    def calibration_progress(self) -> float:
        if self.calibrated:
            return 1.0
        return (len(self._flat) + len(self._motion)) / (self.n_flat + self.n_motion)

    def _collect(self, points: np.ndarray, conf: np.ndarray) -> None:
        if len(self._flat) < self.n_flat:
            self._flat.append((points, conf))
            return
        self._seen += 1
        if self._seen % self.motion_stride == 0:
            self._motion.append((points, conf))
        if len(self._motion) >= self.n_motion:
            fp, fc = map(np.array, zip(*self._flat))
            mp, mc = map(np.array, zip(*self._motion))
            self.skeleton = sk.calibrate(fp, mp, fc, mc)
            self.fitter = sk.SkeletonFitter(self.skeleton)

    def process(self, stamp: float, points: np.ndarray, confidence: np.ndarray
                ) -> CaptureFrame | None:
        points = np.asarray(points, dtype=float).reshape(sk.N_MARKERS, 3)
        conf = np.clip(np.nan_to_num(np.asarray(confidence, dtype=float)), 0.0, 1.0)
        conf = np.where(np.isfinite(points).all(axis=1), conf, 0.0)
        if self.fitter is None:
            self._collect(np.nan_to_num(points), conf)
            return None
        if np.count_nonzero(conf[_PALM] > 0) < 3 and self._state is None:
            return None  # nothing to anchor the first fit on
        predicted = self.filter.predict(stamp)
        if self._state is None:
            x0 = self.fitter.initial_state(np.nan_to_num(points), conf)
            prior = x0
        else:
            x0 = self._state.copy()
            prior = x0.copy()
            if predicted is not None:
                lo, hi = sk.angle_bounds()
                prior[6:] = np.clip(predicted[:sk.N_ANGLES], lo, hi)
                x0[6:] = prior[6:]
        fit = self.fitter.fit(points, conf, x0=x0, prior=prior)
        measured = np.r_[fit.angles, fit.wrist]
        jconf = joint_confidence(conf)
        angles, jconf = self.filter.update(stamp, measured, jconf)
        self._state = fit.state
        state = np.r_[fit.state[:6], angles[:sk.N_ANGLES]]
        pts = self.skeleton.points(state)
        pconf = np.where(conf > 0, conf, self._hidden_point_confidence(jconf))
        return CaptureFrame(stamp, pts, pconf, angles, jconf, fit.state[:6].copy())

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
