"""Tendon force allocation, seed 003_9124894946db046b eq. (2): tensions f with P f ~= tau,
0 <= f_min <= f <= f_max, per finger, solved exactly.

Each finger is a small box-constrained least-squares problem

    minimise ||P_k f - tau_k||^2 + eps * s_k * sum_i (c / c_i)^2 f_i^2,   f_min <= f <= f_max

where the second term is seed 002_2b1027ed922b5c25's eq. (15) endurance criterion
(sum (F_i / PCSA_i)^2, here with c_i = the tendon's rated tension, c their mean), kept
small (eps, scaled by s_k = trace(P_k^T P_k) / n) so that it only chooses among equally
good solutions and keeps the problem strictly convex. A strictly convex QP over a box has
one minimiser, and it solves the equality system of exactly one pattern of active bounds;
with 4 tendons there are 3^4 = 81 patterns, so all of them are solved in one batched
`numpy.linalg.solve` and the best feasible one is kept: exact, no iteration, no tolerance
to tune. The common case (the unconstrained solution inside the box) is one batched solve
for all fingers. Fingers with the same number of tendons are solved together.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Sequence

import numpy as np

REGULARISATION = 1e-6  # eps above: relative weight of eq. (15) against torque error


@dataclass
class Allocation:
    tensions: np.ndarray   # (n_tendons,) N, always within [f_min, f_max]
    residual: np.ndarray   # (n_joints,) N m, P f - tau on tendon-driven joints (else 0)
    saturated: np.ndarray  # (n_tendons,) bool: at a bound that the torque pushed against


@dataclass(frozen=True)
class FingerProblem:
    """One finger: the joints its tendons act on and the tendons themselves."""

    joints: Sequence[int]
    tendons: Sequence[int]


class _Group:
    """Fingers with the same numbers of joints and tendons, solved as one batch."""

    def __init__(self, fingers: list[FingerProblem]) -> None:
        self.joints = np.array([f.joints for f in fingers], dtype=int)    # (k, m)
        self.tendons = np.array([f.tendons for f in fingers], dtype=int)  # (k, n)
        n = self.tendons.shape[1]
        # per tendon: 0 free, 1 at its lower bound, 2 at its upper bound
        self.patterns = np.array(list(itertools.product((0, 1, 2), repeat=n)), dtype=int)
        self.free = self.patterns == 0
        self.eye = np.eye(n)


class TendonAllocator:
    """tau -> tendon tensions for a hand whose P(q) is block-diagonal by finger."""

    def __init__(self, fingers: Sequence[FingerProblem], n_joints: int, n_tendons: int,
                 f_min: np.ndarray | float, f_max: np.ndarray | float,
                 capacity: np.ndarray | float | None = None) -> None:
        self.n_joints, self.n_tendons = n_joints, n_tendons
        self.f_min = np.broadcast_to(np.asarray(f_min, dtype=float), (n_tendons,)).copy()
        self.f_max = np.broadcast_to(np.asarray(f_max, dtype=float), (n_tendons,)).copy()
        if not (np.all(self.f_min >= 0) and np.all(self.f_max >= self.f_min)):
            raise ValueError("tension bounds must satisfy 0 <= f_min <= f_max")
        cap = self.f_max if capacity is None else np.broadcast_to(
            np.asarray(capacity, dtype=float), (n_tendons,))
        cap = np.maximum(cap, 1e-9)
        self.weight = (np.mean(cap) / cap) ** 2  # eq. (15) weights, mean 1-ish
        by_shape: dict[tuple[int, int], list[FingerProblem]] = {}
        for f in fingers:
            by_shape.setdefault((len(f.joints), len(f.tendons)), []).append(f)
        self.groups = [_Group(g) for g in by_shape.values()]
        self.driven = np.zeros(n_joints, dtype=bool)  # joints a tendon acts on
        for f in fingers:
            self.driven[list(f.joints)] = True

    def solve(self, P: np.ndarray, tau: np.ndarray) -> Allocation:
        """Tensions for joint torques tau (N m) with coupling P (n_joints, n_tendons).
        Non-finite torques are treated as 0 (and their residual reads NaN)."""
        tau = np.asarray(tau, dtype=float)
        finite = np.isfinite(tau)
        target = np.where(finite, tau, 0.0)
        P = np.nan_to_num(np.asarray(P, dtype=float), nan=0.0, posinf=0.0, neginf=0.0)
        f = self.f_min.copy()
        saturated = np.zeros(self.n_tendons, dtype=bool)
        for g in self.groups:
            A = P[g.joints[:, :, None], g.tendons[:, None, :]]  # (k, m, n)
            # beyond +-1e6 N m nothing changes the answer (all bounds active): keep the
            # arithmetic finite
            x, sat = self._solve_group(g, A, np.clip(target[g.joints], -1e6, 1e6), self.f_min[g.tendons],
                                       self.f_max[g.tendons], self.weight[g.tendons])
            f[g.tendons] = x
            saturated[g.tendons] = sat
        f = np.clip(np.nan_to_num(f, nan=0.0), self.f_min, self.f_max)  # belt and braces
        residual = np.where(self.driven, P @ f - target, 0.0)
        residual[~finite & self.driven] = np.nan
        return Allocation(f, residual, saturated)

    @staticmethod
    def _solve_group(g: _Group, A: np.ndarray, b: np.ndarray, lo: np.ndarray,
                     hi: np.ndarray, weight: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = lo.shape[1]
        Q = np.einsum("kmi,kmj->kij", A, A)
        scale = np.trace(Q, axis1=1, axis2=2) / n
        scale = np.where(scale > 0, scale, 1.0)
        Q = Q + (REGULARISATION * scale[:, None] * weight)[:, :, None] * g.eye
        rhs = np.einsum("kmi,km->ki", A, b)
        x = np.linalg.solve(Q, rhs[..., None])[..., 0]
        inside = np.all((x >= lo) & (x <= hi), axis=1)
        sat = np.zeros_like(x, dtype=bool)
        out = np.flatnonzero(~inside)
        if len(out):  # every finger outside the box in one batched solve
            x[out], sat[out] = _enumerate(g, Q[out], rhs[out], lo[out], hi[out])
        return x, sat


def _enumerate(g: _Group, Q: np.ndarray, rhs: np.ndarray, lo: np.ndarray,
               hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The exact minimisers of 1/2 x^T Q x - rhs^T x over lo <= x <= hi, for k fingers
    ((k, n, n), (k, n), ...): every pattern of active bounds solved at once (free rows keep
    Q, fixed rows read x_i = bound), the best feasible kept per finger. "All at the lower
    bound" is always feasible, so one always exists."""
    free = g.free[None]                                        # (1, p, n)
    bound = np.where(g.patterns[None] == 2, hi[:, None], lo[:, None])  # (k, p, n)
    systems = np.where(free[..., None], Q[:, None], g.eye)     # (k, p, n, n)
    xs = np.linalg.solve(systems, np.where(free, rhs[:, None], bound)[..., None])[..., 0]
    xs = np.where(free, xs, bound)
    tol = 1e-9 * (1.0 + np.abs(hi))[:, None]
    feasible = np.all((xs >= lo[:, None] - tol) & (xs <= hi[:, None] + tol), axis=2)
    cost = 0.5 * np.einsum("kpi,kij,kpj->kp", xs, Q, xs) - np.einsum("kpi,ki->kp", xs, rhs)
    cost[~feasible | ~np.isfinite(cost)] = np.inf
    best = np.argmin(cost, axis=1)
    x = np.clip(xs[np.arange(len(best)), best], lo, hi)
    grad = np.einsum("kij,kj->ki", Q, x) - rhs
    return x, ((x <= lo) & (grad > 0)) | ((x >= hi) & (grad < 0))
