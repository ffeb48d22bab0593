"""Joint targets from trajectory_msgs/JointTrajectory, as plain arrays (no middleware).

A message's points are joined by cubic Hermite segments that pass through each point at
its `time_from_start` (counted from `header.stamp`, or from arrival when the stamp is 0);
where a point gives no velocities they are estimated (the mean of the neighbouring
slopes, 0 where the path turns and at the last point). The first segment starts from
where the current reference is at arrival (so a new message pre-empts smoothly), and it
is stretched, with every later point, when it could not be flown within the velocity and
acceleration limits: a single point is therefore approached within those limits, however
soon it asks to be reached. Joints a message does not name keep following what they were
following. Positions are clamped to the joint limits, efforts (feed-forward joint
torques, N m) to +-max_effort and interpolated linearly, the last one held.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from hand_runtime.command_validation import CommandRejected, CommandValidator


class TrajectoryRejected(ValueError):
    """The whole message is refused; the text says why. `invalid_joints`: because of its
    joint names (empty, unknown or repeated), as FollowJointTrajectory tells apart."""

    def __init__(self, text: str, invalid_joints: bool = False) -> None:
        super().__init__(text)
        self.invalid_joints = invalid_joints


@dataclass
class TrajectoryPoint:
    time_from_start: float
    positions: Sequence[float]
    velocities: Sequence[float] = ()
    accelerations: Sequence[float] = ()
    effort: Sequence[float] = ()


@dataclass
class _Plan:
    joints: np.ndarray    # which joints (indices) this plan drives
    times: np.ndarray     # (K,) knot times, s (node clock)
    pos: np.ndarray       # (K, m)
    vel: np.ndarray       # (K, m)
    effort: np.ndarray    # (K, m)


@dataclass
class Reference:
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    effort: np.ndarray


class TrajectoryFollower:
    def __init__(self, names: Sequence[str], lower: np.ndarray, upper: np.ndarray,
                 max_velocity: float, max_acceleration: float, max_effort: float) -> None:
        if not (max_velocity > 0 and max_acceleration > 0 and max_effort >= 0):
            raise ValueError("max_velocity and max_acceleration must be > 0, max_effort >= 0")
        self.names = list(names)
        self._index = {n: i for i, n in enumerate(self.names)}
        self.lower, self.upper = np.asarray(lower, float), np.asarray(upper, float)
        # names, NaN and the limits get the same reaction as every other command topic
        self._validator = CommandValidator(self.names, self.lower, self.upper)
        self.vmax, self.amax, self.emax = max_velocity, max_acceleration, max_effort
        self.plans: list[_Plan] = []
        self.clamped: tuple[str, ...] = ()
        self.stretched = 0.0

    def hold(self, q: np.ndarray, t: float, joints: np.ndarray | None = None) -> None:
        """Stay at q (clamped to the limits), no effort: every joint, forgetting every
        trajectory, or only `joints` (indices; the others keep what they follow)."""
        q = np.clip(np.asarray(q, float), self.lower, self.upper)
        if joints is None:
            joints, self.plans = np.arange(len(self.names)), []
        joints = np.asarray(joints, dtype=int)
        self._release(joints)
        m = len(joints)
        self.plans.append(_Plan(joints, np.array([t]), q[joints][None].copy(),
                                np.zeros((1, m)), np.zeros((1, m))))

    def stop(self, q: np.ndarray, t: float, joints: np.ndarray) -> None:
        """Bring `joints` (indices) to rest at q (clamped to the limits) as soon as the
        velocity and acceleration limits allow from where the reference is now; the other
        joints keep what they follow."""
        names = [self.names[j] for j in joints]
        self.set(t, None, names, [TrajectoryPoint(0.0, np.asarray(q, float)[joints])])

    def set(self, t_now: float, start: float | None, names: Sequence[str],
            points: Sequence[TrajectoryPoint]) -> float:
        """Follow a new trajectory (pre-empting what the named joints followed); the time
        its last point is reached (node clock, after any stretching to the limits)."""
        joints, pos, clamped = self.validate(names, points)
        if not self.plans:
            raise TrajectoryRejected("no current state yet (waiting for joint states)")
        pts = list(points)
        t0 = t_now if start is None else max(t_now, start)
        now = self.sample(t_now)
        m = len(joints)
        tfs = np.array([p.time_from_start for p in pts])
        self.clamped = clamped
        times = np.concatenate([[t_now], t0 + tfs])
        P = np.vstack([now.position[joints], pos])
        given_vel = [len(p.velocities) == m for p in pts]
        V = np.vstack([now.velocity[joints], np.zeros((len(pts), m))])
        for k, p in enumerate(pts):
            if given_vel[k]:
                V[k + 1] = np.clip(np.asarray(p.velocities, float), -self.vmax, self.vmax)
        for k in range(1, len(pts)):  # interior points without velocities
            if not given_vel[k - 1]:
                V[k] = _estimate_velocity(P[k - 1:k + 2], times[k - 1:k + 2])
        E = np.vstack([now.effort[joints], np.zeros((len(pts), m))])
        for k, p in enumerate(pts):
            if len(p.effort) == m:
                E[k + 1] = np.clip(np.asarray(p.effort, float), -self.emax, self.emax)
        # First segment: at least as long as the limits need; later points move with it.
        need = max(_min_duration(P[0], V[0], P[1], V[1], self.vmax, self.amax), 1e-6)
        self.stretched = max(0.0, need - (times[1] - times[0]))
        times[1:] += self.stretched
        self._release(joints)
        self.plans.append(_Plan(joints, times, P, V, E))
        return float(times[-1])

    def _release(self, joints: np.ndarray) -> None:
        """The plans stop driving `joints` (a plan left with none is dropped)."""
        for plan in self.plans:
            keep = ~np.isin(plan.joints, joints)
            plan.joints, plan.pos, plan.vel, plan.effort = (
                plan.joints[keep], plan.pos[:, keep], plan.vel[:, keep], plan.effort[:, keep])
        self.plans = [p for p in self.plans if len(p.joints)]

    def sample(self, t: float) -> Reference:
        n = len(self.names)
        ref = Reference(np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n))
        for plan in self.plans:
            p, v, a, e = _evaluate(plan, t)
            ref.position[plan.joints], ref.velocity[plan.joints] = p, v
            ref.acceleration[plan.joints], ref.effort[plan.joints] = a, e
        inside = (ref.position > self.lower) & (ref.position < self.upper)
        ref.position = np.clip(ref.position, self.lower, self.upper)
        ref.velocity = np.where(inside, ref.velocity, 0.0)
        ref.acceleration = np.where(inside, ref.acceleration, 0.0)
        return ref

    def validate(self, names: Sequence[str], points: Sequence[TrajectoryPoint]
                  ) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
        """Joint indices, the (K, m) positions clamped to the limits and the clamped
        names; TrajectoryRejected if the whole trajectory is refused. Changes nothing."""
        names = list(names)
        if not names:
            raise TrajectoryRejected("no joint_names", invalid_joints=True)
        bad_names = len(set(names)) != len(names) or not set(names) <= self._index.keys()
        if not points:
            raise TrajectoryRejected("no points", invalid_joints=bad_names)
        m, last = len(names), -np.inf
        rows, clamped = [], set()
        for k, p in enumerate(points):
            try:
                cmd = self._validator.check(names, p.positions)
            except CommandRejected as exc:
                raise TrajectoryRejected(f"point {k}: {exc}", invalid_joints=bad_names) from None
            rows.append(cmd.values)
            clamped.update(cmd.clamped)
            for field in ("velocities", "accelerations", "effort"):
                size = len(getattr(p, field))
                if size not in (0, m):
                    raise TrajectoryRejected(f"point {k}: {size} {field} for {m} joint names")
            values = np.concatenate([np.asarray(getattr(p, f), float).reshape(-1) for f in
                                     ("velocities", "accelerations", "effort")])
            if not np.all(np.isfinite(values)) or not np.isfinite(p.time_from_start):
                raise TrajectoryRejected(f"point {k}: NaN or infinite value")
            if p.time_from_start < 0 or p.time_from_start <= last:
                raise TrajectoryRejected(f"point {k}: time_from_start must be >= 0 and "
                                         "increase from point to point")
            last = p.time_from_start
        joints = cmd.indices
        return joints, np.array(rows), tuple(n for n in names if n in clamped)


def _estimate_velocity(p: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Velocity at the middle of three knots: mean of the two slopes, 0 at a turn."""
    if len(p) < 3:
        return np.zeros(p.shape[1])
    s1 = (p[1] - p[0]) / max(t[1] - t[0], 1e-9)
    s2 = (p[2] - p[1]) / max(t[2] - t[1], 1e-9)
    return np.where(s1 * s2 > 0, 0.5 * (s1 + s2), 0.0)


def _hermite(p0, v0, p1, v1, T, s):
    """Cubic Hermite at normalised time s in [0, 1]: position, velocity, acceleration."""
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    d00, d10, d01, d11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
    a00, a10, a01, a11 = 12 * s - 6, 6 * s - 4, -12 * s + 6, 6 * s - 2
    pos = h00 * p0 + h10 * T * v0 + h01 * p1 + h11 * T * v1
    vel = (d00 * p0 + d10 * T * v0 + d01 * p1 + d11 * T * v1) / T
    acc = (a00 * p0 + a10 * T * v0 + a01 * p1 + a11 * T * v1) / T**2
    return pos, vel, acc


def _min_duration(p0: np.ndarray, v0: np.ndarray, p1: np.ndarray, v1: np.ndarray,
                  vmax: float, amax: float) -> float:
    """Shortest T for which the cubic from (p0, v0) to (p1, v1) stays within the limits
    (rest-to-rest closed form as the first guess, then checked on a grid)."""
    dist = float(np.max(np.abs(p1 - p0), initial=0.0))
    if dist == 0.0 and not np.any(v0) and not np.any(v1):
        return 0.0
    T = max(1.5 * dist / vmax, np.sqrt(6.0 * dist / amax), 1e-3)
    s = np.linspace(0.0, 1.0, 21)[:, None]
    for _ in range(40):
        _, vel, acc = _hermite(p0, v0, p1, v1, T, s)
        if np.max(np.abs(vel)) <= vmax * 1.001 and np.max(np.abs(acc)) <= amax * 1.001:
            return T
        T *= 1.15
    return T


def _evaluate(plan: _Plan, t: float):
    times = plan.times
    if len(times) == 1 or t >= times[-1]:
        return plan.pos[-1], np.zeros(len(plan.joints)), np.zeros(len(plan.joints)), \
            plan.effort[-1]
    if t <= times[0]:
        return plan.pos[0], plan.vel[0], np.zeros(len(plan.joints)), plan.effort[0]
    k = int(np.searchsorted(times, t, side="right")) - 1
    T = times[k + 1] - times[k]
    s = (t - times[k]) / T
    p, v, a = _hermite(plan.pos[k], plan.vel[k], plan.pos[k + 1], plan.vel[k + 1], T, s)
    e = plan.effort[k] + s * (plan.effort[k + 1] - plan.effort[k])
    return p, v, a, e
