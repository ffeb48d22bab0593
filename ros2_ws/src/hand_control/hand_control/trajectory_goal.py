"""FollowJointTrajectory goals as plain state (no middleware): which goals are refused,
the tolerances a goal is judged by, and when and how it ends.

As ros2_control's joint_trajectory_controller judges them:

- a goal names known joints, each once (else INVALID_JOINTS), and its points are what
  /hand/joint_targets accepts (else INVALID_GOAL): positions beyond the joint limits are
  clamped with a warning, as on the topic, and the goal is judged against the clamped
  targets; a stamped trajectory that ends before it arrives is OLD_HEADER_TIMESTAMP;
- tolerances per joint (control_msgs/JointTolerance): > 0 is the tolerance, 0 keeps the
  controller's default, -1 erases it (not checked); any other negative is INVALID_GOAL.
  A joint that is not the goal's is not judged; an unknown one is INVALID_JOINTS.
  goal_time_tolerance 0 keeps the default; a time limit of 0 waits for the goal
  tolerance without a limit (as joint_trajectory_controller);
- until the last point's time the error (desired - measured) must stay inside the path
  tolerance (PATH_TOLERANCE_VIOLATED); from then on the goal succeeds as soon as it is
  inside the goal tolerance, and fails (GOAL_TOLERANCE_VIOLATED) once it has not been for
  longer than the goal time tolerance. Acceleration is not measured, so an acceleration
  tolerance is accepted but never violated.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from hand_control.trajectory import TrajectoryFollower, TrajectoryPoint, TrajectoryRejected

# control_msgs/action/FollowJointTrajectory Result.error_code (the node's test checks
# them against the generated class)
SUCCESSFUL = 0
INVALID_GOAL = -1
INVALID_JOINTS = -2
OLD_HEADER_TIMESTAMP = -3
PATH_TOLERANCE_VIOLATED = -4
GOAL_TOLERANCE_VIOLATED = -5
CODE_NAMES = {SUCCESSFUL: "SUCCESSFUL", INVALID_GOAL: "INVALID_GOAL",
              INVALID_JOINTS: "INVALID_JOINTS", OLD_HEADER_TIMESTAMP: "OLD_HEADER_TIMESTAMP",
              PATH_TOLERANCE_VIOLATED: "PATH_TOLERANCE_VIOLATED",
              GOAL_TOLERANCE_VIOLATED: "GOAL_TOLERANCE_VIOLATED"}

ERASE = -1.0  # JointTolerance: "no tolerance" for this joint


class GoalRejected(ValueError):
    """A goal refused before it starts: error_code says which kind, the text why."""

    def __init__(self, error_code: int, text: str) -> None:
        super().__init__(text)
        self.error_code = error_code


@dataclass(frozen=True)
class JointTolerance:
    """control_msgs/JointTolerance: rad, rad/s, rad/s^2."""

    name: str
    position: float = 0.0
    velocity: float = 0.0
    acceleration: float = 0.0


@dataclass(frozen=True)
class DefaultTolerances:
    """The controller's own tolerances (0: not checked), for goals that give none."""

    path_position: float = 0.0   # rad while moving
    goal_position: float = 0.05  # rad at the end
    goal_velocity: float = 0.05  # rad/s at the end (stopped_velocity_tolerance)
    goal_time: float = 1.0       # s after the last point's time (0: no limit)

    def __post_init__(self) -> None:
        if min(self.path_position, self.goal_position, self.goal_velocity,
               self.goal_time) < 0:
            raise ValueError("default tolerances must be >= 0 (0: not checked)")


@dataclass(frozen=True)
class Tolerances:
    """Per goal joint: columns position, velocity, acceleration; 0 = not checked."""

    path: np.ndarray
    goal: np.ndarray
    goal_time: float


@dataclass(frozen=True)
class Outcome:
    """How a goal ended: status succeeded, aborted or canceled, and the result fields."""

    status: str
    error_code: int
    error_string: str


@dataclass(frozen=True)
class CheckedGoal:
    """A goal that may start: its joint indices and the tolerances it is judged by."""

    joints: np.ndarray
    tolerances: Tolerances
    clamped: tuple[str, ...] = ()


def _resolve(value: float, default: float, what: str) -> float:
    if value > 0:
        return float(value)
    if value == 0:
        return float(default)
    if abs(value - ERASE) < 1e-6:
        return 0.0
    raise GoalRejected(INVALID_GOAL, f"{what} is {value:g}: a tolerance is > 0, 0 (the "
                       "default) or -1 (none)")


def resolve_tolerances(names: Sequence[str], known: Sequence[str],
                       defaults: DefaultTolerances, path: Sequence[JointTolerance],
                       goal: Sequence[JointTolerance], goal_time: float) -> Tolerances:
    """The tolerances of a goal on joints `names` (see the module text)."""
    index = {n: k for k, n in enumerate(names)}
    tables = []
    for kind, given, base in (("path", path, (defaults.path_position, 0.0, 0.0)),
                              ("goal", goal, (defaults.goal_position,
                                              defaults.goal_velocity, 0.0))):
        table = np.tile(np.array(base, dtype=float), (len(names), 1))
        for tol in given:
            if tol.name not in known:
                raise GoalRejected(INVALID_JOINTS, f"{kind}_tolerance names unknown joint "
                                   f"{tol.name!r}")
            k = index.get(tol.name)
            if k is None:
                continue  # a joint this goal does not move is not judged by it
            for col, attr in enumerate(("position", "velocity", "acceleration")):
                table[k, col] = _resolve(getattr(tol, attr), base[col],
                                         f"{kind}_tolerance {attr} of {tol.name}")
        tables.append(table)
    if not np.isfinite(goal_time) or goal_time < 0:
        raise GoalRejected(INVALID_GOAL, f"goal_time_tolerance is {goal_time:g} s (< 0)")
    return Tolerances(tables[0], tables[1],
                      float(goal_time) if goal_time > 0 else defaults.goal_time)


def check_goal(follower: TrajectoryFollower, t_now: float, start: float | None,
               names: Sequence[str], points: Sequence[TrajectoryPoint],
               defaults: DefaultTolerances, path: Sequence[JointTolerance] = (),
               goal: Sequence[JointTolerance] = (), goal_time: float = 0.0,
               multi_dof_joints: int = 0) -> CheckedGoal:
    """Whether a goal may start at t_now (GoalRejected if not); `start`: the trajectory's
    header stamp on the node clock, None for "now" (stamp 0)."""
    if multi_dof_joints:
        raise GoalRejected(INVALID_JOINTS, "multi_dof_trajectory: this hand has no "
                           "multi-DOF joints")
    try:
        joints, _, clamped = follower.validate(names, points)
    except TrajectoryRejected as exc:
        raise GoalRejected(INVALID_JOINTS if exc.invalid_joints else INVALID_GOAL,
                           str(exc)) from None
    if start is not None and start + points[-1].time_from_start < t_now:
        raise GoalRejected(OLD_HEADER_TIMESTAMP, f"the trajectory stamped {start:.3f} s "
                           f"ends at {start + points[-1].time_from_start:.3f} s, before "
                           f"now ({t_now:.3f} s)")
    tolerances = resolve_tolerances(names, follower.names, defaults, path, goal, goal_time)
    return CheckedGoal(joints, tolerances, clamped)


@dataclass
class GoalState:
    """One executing goal: judged on each control update until it ends."""

    names: list[str]
    joints: np.ndarray            # indices of the goal's joints in the hand's order
    end_time: float               # s on the node clock: the last point's time
    tolerances: Tolerances
    outcome: Outcome | None = None
    cancel_requested: bool = False
    # the last update's values on the goal's joints, for feedback
    desired: np.ndarray = field(default_factory=lambda: np.zeros(0))
    desired_velocity: np.ndarray = field(default_factory=lambda: np.zeros(0))
    desired_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(0))
    actual: np.ndarray = field(default_factory=lambda: np.zeros(0))
    actual_velocity: np.ndarray = field(default_factory=lambda: np.zeros(0))
    _sampled: bool = False

    @property
    def active(self) -> bool:
        return self.outcome is None

    @property
    def sampled(self) -> bool:
        """At least one update has judged it (so feedback has values)."""
        return self._sampled

    def update(self, t: float, desired: np.ndarray, desired_velocity: np.ndarray,
               desired_acceleration: np.ndarray, actual: np.ndarray,
               actual_velocity: np.ndarray) -> Outcome | None:
        """Judge the measured state (whole-hand arrays) at time t; the outcome if the goal
        ends now."""
        if self.outcome is not None:
            return None
        j = self.joints
        self.desired, self.desired_velocity = desired[j], desired_velocity[j]
        self.desired_acceleration = desired_acceleration[j]
        self.actual, self.actual_velocity = actual[j], actual_velocity[j]
        first, self._sampled = not self._sampled, True
        err = np.stack([self.desired - self.actual,
                        self.desired_velocity - self.actual_velocity,
                        np.zeros(len(j))], axis=1)
        # the path tolerance also on the first update, in case that is already the end
        if t < self.end_time or first:
            bad = _violations(err, self.tolerances.path)
            if bad:
                return self._end("aborted", PATH_TOLERANCE_VIOLATED,
                                 f"path tolerance violated: {self._describe(bad, err)}")
        if t < self.end_time:
            return None
        bad = _violations(err, self.tolerances.goal)
        if not bad:
            return self._end("succeeded", SUCCESSFUL, "")
        late = t - self.end_time
        if self.tolerances.goal_time > 0 and late > self.tolerances.goal_time:
            return self._end("aborted", GOAL_TOLERANCE_VIOLATED,
                             f"goal tolerance not reached {late:.3f} s after the last "
                             f"point's time (goal_time_tolerance "
                             f"{self.tolerances.goal_time:g} s): {self._describe(bad, err)}")
        return None

    def request_cancel(self) -> None:
        """A client asked to cancel (the shell ends it with cancel() once it may)."""
        self.cancel_requested = True

    def cancel(self) -> Outcome | None:
        """End it as canceled; None if it had already ended."""
        return self._end("canceled", SUCCESSFUL, "canceled: holding the present posture") \
            if self.outcome is None else None

    def abort(self, error_code: int, text: str) -> Outcome | None:
        """End it from outside (pre-empted, estop); None if it had already ended."""
        return self._end("aborted", error_code, text) if self.outcome is None else None

    def _end(self, status: str, code: int, text: str) -> Outcome:
        self.outcome = Outcome(status, code, text)
        return self.outcome

    def _describe(self, bad: list[tuple[int, int]], err: np.ndarray) -> str:
        what = ("position", "velocity", "acceleration")
        return ", ".join(f"{self.names[k]} {what[c]} error {err[k, c]:+.4f}"
                         for k, c in bad[:4])


def _violations(err: np.ndarray, tol: np.ndarray) -> list[tuple[int, int]]:
    """(joint, column) where a checked tolerance (> 0) is exceeded."""
    rows, cols = np.nonzero((tol > 0) & (np.abs(err) > tol))
    return list(zip(rows.tolist(), cols.tolist()))
