"""Joint-angle filtering with occlusion: predict, lower the confidence, never jump.

Observed joints go through a One Euro filter. A joint whose markers are hidden comes with
an estimate of lower confidence (the skeleton fit's, from the hand's coupling and synergy
priors and the markers still seen): the output walks toward it at a bounded rate, and its
confidence falls each frame. With no estimate at all (NaN) it is predicted (its last
velocity, decaying, so a hidden finger coasts to a stop rather than flying off). When the
markers come back, the output walks to the new measurement at a bounded rate instead of
jumping to it.
"""

from __future__ import annotations

import numpy as np

from .one_euro import OneEuroFilter


class JointFilter:
    """Filter for n joint angles with per-joint confidences in [0, 1].

    `seen_threshold`: a joint with at least this confidence counts as measured.
    `velocity_decay`: per-frame factor on the predicted velocity of a hidden joint.
    `confidence_decay`: per-frame factor on a hidden joint's confidence.
    `recovery_rate`: rad/s, the fastest the output moves toward a re-acquired measurement.
    `estimate_rate`: rad/s, the fastest the output follows a hidden joint's estimate.
    `max_step`: rad, the most any joint moves in one frame (however long the frame: a slow
    camera must not make a jump; 0.15 rad at 30 Hz is 4.5 rad/s, above a calm grasp's
    ~3 rad/s peak).
    """

    def __init__(self, n: int, min_cutoff: float = 1.5, beta: float = 0.5,
                 seen_threshold: float = 0.3, velocity_decay: float = 0.7,
                 confidence_decay: float = 0.8, recovery_rate: float = 3.0,
                 estimate_rate: float = 4.0, max_step: float = 0.15) -> None:
        self.n = n
        self.one_euro = OneEuroFilter(min_cutoff, beta)
        self.seen_threshold = seen_threshold
        self.velocity_decay = velocity_decay
        self.confidence_decay = confidence_decay
        self.recovery_rate = recovery_rate
        self.estimate_rate = estimate_rate
        self.max_step = max_step
        self.x: np.ndarray | None = None
        self.v = np.zeros(n)
        self.confidence = np.zeros(n)
        self.recovering = np.zeros(n, dtype=bool)
        self.seen = np.zeros(n, dtype=bool)
        self.t: float | None = None

    def predict(self, t: float) -> np.ndarray | None:
        """Where the joints are expected at time t (None before the first update)."""
        if self.x is None or self.t is None:
            return None
        return self.x + self.v * max(t - self.t, 0.0)

    def update(self, t: float, measured: np.ndarray, confidence: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
        """One frame: measured angles (n,) and confidences (n,) -> (angles, confidences)."""
        measured = np.asarray(measured, dtype=float)
        conf = np.clip(np.nan_to_num(np.asarray(confidence, dtype=float)), 0.0, 1.0)
        seen = (conf >= self.seen_threshold) & np.isfinite(measured)
        if self.x is None or self.t is None:
            start = np.where(np.isfinite(measured), measured, 0.0)
            self.x, self.t = start.copy(), t
            self.one_euro.set_state(t, start, np.zeros(self.n))
            self.confidence = np.where(seen, conf, 0.0)
            self.seen = seen
            return self.x.copy(), self.confidence.copy()
        dt = t - self.t
        if dt <= 0:  # a repeated or out-of-order stamp: hold
            return self.x.copy(), self.confidence.copy()
        estimated = ~seen & np.isfinite(measured)
        filtered = self.one_euro(t, np.where(seen | estimated, measured, self.x + self.v * dt))
        out = self.x.copy()
        # hidden, no estimate: coast on a decaying velocity
        coast = ~seen & ~estimated
        self.v = np.where(seen, self.one_euro.dx, self.v * self.velocity_decay)
        out[coast] = (self.x + self.v * dt)[coast]
        # hidden with an estimate: walk toward it at a bounded rate
        lim = min(self.estimate_rate * dt, self.max_step)
        out[estimated] = (self.x + np.clip(filtered - self.x, -lim, lim))[estimated]
        self.v[estimated] = ((out - self.x) / dt)[estimated]
        # re-acquired or still recovering: walk toward the measurement at a bounded rate
        self.recovering |= seen & ~self.seen
        lim = min(self.recovery_rate * dt, self.max_step)
        step = np.clip(filtered - self.x, -lim, lim)
        walk = seen & self.recovering
        out[walk] = (self.x + step)[walk]
        # tracked: the One Euro output, no faster than max_step a frame (a noisy fit of a
        # short phalanx can swing the filter's adaptive cutoff up for a frame)
        track = seen & ~self.recovering
        out[track] = (self.x + np.clip(filtered - self.x, -self.max_step, self.max_step))[track]
        self.recovering &= ~(np.abs(filtered - out) < lim)
        self.confidence = np.where(seen, conf, self.confidence * self.confidence_decay)
        # keep the One Euro state on the output so a hidden joint resumes smoothly
        self.one_euro.set_state(t, out, np.where(seen, self.one_euro.dx, self.v))
        self.x, self.t, self.seen = out, t, seen
        return out.copy(), self.confidence.copy()
