"""The One Euro filter (Casiez, Roussel and Vogel, CHI 2012), vectorised over channels.

A first-order low-pass whose cutoff rises with the signal's speed: still hands are smoothed
hard (little jitter), a fast grasp passes with little lag.
"""

from __future__ import annotations

import numpy as np


def _alpha(cutoff: np.ndarray, dt: float) -> np.ndarray:
    tau = 1.0 / (2.0 * np.pi * cutoff)
    return 1.0 / (1.0 + tau / dt)


class OneEuroFilter:
    """x_hat = lowpass(x, fc), fc = min_cutoff + beta * |lowpass(dx/dt, d_cutoff)|.

    min_cutoff Hz sets the smoothing at rest, beta (s/unit) how fast the cutoff opens with
    speed, d_cutoff Hz smooths the speed estimate.
    """

    def __init__(self, min_cutoff: float = 1.5, beta: float = 0.5, d_cutoff: float = 1.0) -> None:
        if min_cutoff <= 0 or d_cutoff <= 0 or beta < 0:
            raise ValueError("min_cutoff and d_cutoff must be > 0, beta >= 0")
        self.min_cutoff, self.beta, self.d_cutoff = min_cutoff, beta, d_cutoff
        self.x: np.ndarray | None = None
        self.dx: np.ndarray | None = None
        self.t: float | None = None

    def reset(self) -> None:
        self.x = self.dx = self.t = None

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if self.x is None or self.t is None or t <= self.t:
            if self.x is None or self.t is None:
                self.x, self.dx, self.t = x.copy(), np.zeros_like(x), t
            return self.x.copy()
        dt = t - self.t
        a_d = _alpha(np.full_like(x, self.d_cutoff), dt)
        self.dx = a_d * (x - self.x) / dt + (1 - a_d) * self.dx
        cutoff = self.min_cutoff + self.beta * np.abs(self.dx)
        a = _alpha(cutoff, dt)
        self.x = a * x + (1 - a) * self.x
        self.t = t
        return self.x.copy()

    def set_state(self, t: float, x: np.ndarray, dx: np.ndarray) -> None:
        """Overwrite the filter's state (used while a channel is predicted, not measured)."""
        self.x, self.dx, self.t = np.asarray(x, float).copy(), np.asarray(dx, float).copy(), t
