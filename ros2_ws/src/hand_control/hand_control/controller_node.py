"""The computed-torque tendon controller node: joint targets in, servo drum angles out.

Subscribes /hand/joint_states, /hand/tendon_forces and /hand/actuator_states (measured
tensions and drum angles, reported on /diagnostics), /hand/<finger>/tip_wrench (only with
compensate_tip_wrench), /hand/joint_targets (trajectory_msgs/JointTrajectory; a single
point is a set point, approached within max_velocity and max_acceleration; a point's
`effort` is a feed-forward joint torque, N m, e.g. the squeeze of a grasp) and
/hand/estop. Serves the action ~/follow_joint_trajectory
(control_msgs/action/FollowJointTrajectory, /hand/hand_control/follow_joint_trajectory by
default: path and goal tolerances, goal time tolerance, feedback at action_monitor_rate,
cancel, a new goal pre-empts the old one, estop aborts it). Publishes
/hand/actuator_commands (drum angles), /hand/controller/state (JointState per joint:
position = tracking error rad, velocity = its rate rad/s, effort = torque the tendons
cannot give, N m), /hand/controller/tensions (JointState per tendon: effort = allocated
joint-side tension N, position = motor-side tension N) and /diagnostics.

Safety: targets are clamped to the joint limits; joint states older than
joint_state_timeout make it hold the last command (WARN on /diagnostics); while
/hand/estop is true nothing is commanded, and on release it holds where the hand is; bad
targets (NaN, unknown names, wrong lengths, non-increasing times) are refused with a
rate-limited warning, bad goals are rejected.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
try:  # built at make setup; on a system Jazzy: apt install ros-jazzy-control-msgs
    from control_msgs.action import FollowJointTrajectory
except ImportError:  # the topic interface works without it; the action is then off
    FollowJointTrajectory = None
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import CallbackGroup
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from hand_control.controller import MODES, TendonController
from hand_control.joint_state_decoder import DecodeError, JointStateDecoder
from hand_control.trajectory import TrajectoryFollower, TrajectoryPoint, TrajectoryRejected
from hand_control.trajectory_goal import (
    CODE_NAMES, INVALID_GOAL, CheckedGoal, DefaultTolerances, GoalRejected, GoalState,
    JointTolerance, Outcome, check_goal,
)
from hand_description import HandModel, load_hand
from hand_runtime import ParameterSpec, declare_parameters, run_node
from hand_runtime.estop import subscribe_any_durability
from hand_runtime.fixed_layout_encoders import JointStateEncoder

THROTTLE = 1.0  # s between repeats of one kind of warning
_EMPTY = np.zeros(0)


def _seconds(stamp: Any) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def _points(msg_points: Any) -> list[TrajectoryPoint]:
    return [TrajectoryPoint(_seconds(p.time_from_start), p.positions, p.velocities,
                            p.accelerations, p.effort) for p in msg_points]


def _start(traj: JointTrajectory) -> float | None:
    """When the trajectory starts on the node clock: its stamp, or None (0: on arrival)."""
    stamp = _seconds(traj.header.stamp)
    return stamp if stamp > 0 else None


def _tolerances(items: Any) -> list[JointTolerance]:
    return [JointTolerance(t.name, t.position, t.velocity, t.acceleration) for t in items]


@dataclass
class _Goal:
    """The executing goal: its handle, its judged state, the result its execution awaits."""

    handle: ServerGoalHandle
    state: GoalState
    result: Future
    last_feedback: float = -math.inf


def _goal_key(handle: ServerGoalHandle) -> bytes:
    return bytes(handle.goal_id.uuid)


class _Polled(CallbackGroup):
    """Subscriptions the executor never waits on: their latest message is taken when it
    is wanted (tendon_forces and actuator_states come at 250 Hz and are read once per
    diagnostics period; each message would otherwise cost a whole executor wake-up,
    as much again as the joint state it comes with)."""

    def can_execute(self, entity: Any) -> bool:
        return False

    def beginning_execution(self, entity: Any) -> bool:
        return False

    def ending_execution(self, entity: Any) -> None:
        pass


def _take_latest(subscription: Any) -> Any:
    """The newest message waiting in a polled subscription (None if none came)."""
    latest = None
    with subscription.handle:
        while (taken := subscription.handle.take_message(subscription.msg_type,
                                                         subscription.raw)) is not None:
            latest = taken[0]
    return latest


class ControllerNode(Node):
    PARAMETERS = [
        ParameterSpec("preset", "pupin", "hand preset (pupin, dexterous17, human22) or a "
                      "parameter YAML file"),
        ParameterSpec("mjcf", "", "path to any MJCF hand (overrides preset)"),
        ParameterSpec("rate", 250.0, "control loop rate on the node's clock, Hz"),
        ParameterSpec("mode", "computed_torque", f"control law: {', '.join(MODES)} "
                      "(pd: PD + gravity + return-spring baseline)"),
        ParameterSpec("frequency", 80.0, "closed-loop natural frequency of each joint, "
                      "rad/s (K_p = w^2, K_d = 2 zeta w)"),
        ParameterSpec("damping_ratio", 1.0, "closed-loop damping ratio zeta"),
        ParameterSpec("approach_speed", 8.0, "largest speed, rad/s, at which the "
                      "feedback closes a tracking error (a step is approached at this "
                      "speed, within what the 5 rad/s drums can wind)"),
        ParameterSpec("approach_lead", 0.5, "fraction, 0..1, of that catch-up speed the "
                      "drums lead by (their servo lag times the cable speed it asks for)"),
        ParameterSpec("capstan_band", 0.05, "tracking error, rad, inside which a resting "
                      "cable gets no capstan compensation toward the target (a switching "
                      "e^(+-mu alpha) factor kept held postures in a limit cycle)"),
        ParameterSpec("friction_band", 0.005, "the same for the joints' Coulomb "
                      "friction compensation, rad"),
        ParameterSpec("min_tension", 0.2, "least tendon tension, N (keeps cables taut)"),
        ParameterSpec("max_tension", 0.0, "most tendon tension, N (0: the rated tension "
                      "of the hand, 89 N on the Pupin hand; never above it)"),
        ParameterSpec("servo_lag", -1.0, "position servo ramp lag to lead by, s (-1: "
                      "from the model's servo gains)"),
        ParameterSpec("compensate_tip_wrench", False, "subtract J^T F of the measured "
                      "fingertip wrenches (for known payloads; off for grasping, where "
                      "the contact force is the squeeze itself); only then are the "
                      "<finger>/tip_wrench topics subscribed"),
        ParameterSpec("joint_state_timeout", 0.05, "joint states older than this, s, "
                      "make the controller hold its last command"),
        ParameterSpec("max_velocity", 3.0, "joint speed limit of set-point approaches, rad/s"),
        ParameterSpec("max_acceleration", 40.0, "joint acceleration limit of set-point "
                      "approaches, rad/s^2"),
        ParameterSpec("max_effort", 0.2, "feed-forward joint torque limit, N m"),
        ParameterSpec("diagnostics_period", 1.0, "seconds between /diagnostics messages"),
        ParameterSpec("path_tolerance", 0.0, "FollowJointTrajectory: default position "
                      "tolerance while moving, rad (0: not checked)"),
        ParameterSpec("goal_tolerance", 0.05, "FollowJointTrajectory: default position "
                      "tolerance at the end, rad (0: not checked)"),
        ParameterSpec("stopped_velocity_tolerance", 0.05, "FollowJointTrajectory: default "
                      "velocity tolerance at the end, rad/s (0: not checked)"),
        ParameterSpec("goal_time", 1.0, "FollowJointTrajectory: default time after the last "
                      "point within which the goal tolerance must be met, s (0: no limit)"),
        ParameterSpec("action_monitor_rate", 20.0, "FollowJointTrajectory feedback per "
                      "second, Hz"),
    ]

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("hand_control", namespace=kwargs.pop("namespace", "/hand"), **kwargs)
        self.p = declare_parameters(self, self.PARAMETERS)
        for name in ("rate", "joint_state_timeout", "action_monitor_rate",
                     "diagnostics_period"):
            if not self.p[name] > 0:
                raise ValueError(f"parameter {name} must be > 0, got {self.p[name]}")
        for name in ("path_tolerance", "goal_tolerance", "stopped_velocity_tolerance",
                     "goal_time"):
            if not self.p[name] >= 0:
                raise ValueError(f"parameter {name} must be >= 0 (0: not checked), got "
                                 f"{self.p[name]}")
        self.defaults = DefaultTolerances(
            self.p["path_tolerance"], self.p["goal_tolerance"],
            self.p["stopped_velocity_tolerance"], self.p["goal_time"])
        self.hand = self._load_hand()
        lag = self.p["servo_lag"]
        self.ctl = TendonController(
            self.hand, mode=self.p["mode"], frequency=self.p["frequency"],
            damping_ratio=self.p["damping_ratio"], min_tension=self.p["min_tension"],
            approach_speed=self.p["approach_speed"], approach_lead=self.p["approach_lead"],
            capstan_band=self.p["capstan_band"], friction_band=self.p["friction_band"],
            max_tension=self.p["max_tension"] or None, servo_lag=None if lag < 0 else lag,
            compensate_tip_wrench=self.p["compensate_tip_wrench"])
        lo, hi = self.hand.joint_limits.T
        self.follower = TrajectoryFollower(self.hand.joint_names, lo, hi,
                                           self.p["max_velocity"], self.p["max_acceleration"],
                                           self.p["max_effort"])
        self._joint_index = {n: i for i, n in enumerate(self.hand.joint_names)}
        n = self.hand.n_joints
        self.q: np.ndarray | None = None
        self.qd: np.ndarray | None = None
        # double buffers: a joint state is assembled in the spare pair, then swapped in
        self._spare = (np.zeros(n), np.zeros(n))
        self._decoder = JointStateDecoder()
        self._layout: tuple[tuple[str, ...], np.ndarray, np.ndarray, bool] | None = None
        self.js_time: float | None = None
        self.received = self.updates = 0  # joint states used, control updates (diagnostics)
        self._last_state_stamp = 0  # ns, of the last joint state used
        self._states_went_back = False
        self.tip_wrench = np.zeros((len(self.hand.finger_names), 6))
        self._measured: dict[str, bytes] = {}  # latest raw tendon_forces, actuator_states
        self.estopped = False
        self.state = "waiting for joint states"
        self.last_output = None
        self._warned: dict[str, float] = {}
        self.last_period_time: float | None = None
        self._period = 1.0 / self.p["rate"]
        self._goal: _Goal | None = None
        self._checked: tuple[Any, CheckedGoal] | None = None  # (goal request, its check)
        self._results: dict[bytes, Future] = {}  # per accepted goal, until executed
        self._wire()
        # The loop's floor fires only 1.5 periods after the last update: each update
        # resets it, so while joint states flow it never wakes the executor.
        self._floor = self.create_timer(1.5 * self._period, self._on_timer)
        self.create_timer(self.p["diagnostics_period"], self._diagnose)
        driven = self.ctl.transmissions.driven_tendons  # a hand may have none
        f_min = float(self.ctl.allocator.f_min[driven].min()) if len(driven) else 0.0
        self.get_logger().info(
            f"controlling '{self.hand.name}' ({self.p['mode']}, {self.p['frequency']:g} rad/s, "
            f"{self.p['rate']:g} Hz, tensions {f_min:g}..{self.ctl.f_max:g} N)")

    def _load_hand(self) -> HandModel:
        if self.p["mjcf"]:
            return HandModel.from_mjcf(self.p["mjcf"])
        return load_hand(self.p["preset"])

    def _wire(self) -> None:
        # Joint states arrive serialized and are decoded straight into numpy (see
        # joint_state_decoder); the measured tendons and servos are polled, raw, for
        # /diagnostics (_Polled). rclpy's default QoS-event handlers (incompatible QoS or
        # type warnings) are kept on the inputs other programs feed; each handler is one
        # more entity in every executor wait.
        quiet_sub = {"event_callbacks": SubscriptionEventCallbacks(use_default_callbacks=False)}
        quiet_pub = {"event_callbacks": PublisherEventCallbacks(use_default_callbacks=False)}
        self._js_sub = self.create_subscription(JointState, "joint_states",
                                                self._on_joint_states, 10, raw=True)
        polled = _Polled()
        # (the callback only runs under an executor that ignores callback groups)
        self._measured_subs = {
            topic: self.create_subscription(
                JointState, topic, lambda data, t=topic: self._measured.__setitem__(t, data),
                1, raw=True, callback_group=polled, **quiet_sub)
            for topic in ("tendon_forces", "actuator_states")}
        if self.p["compensate_tip_wrench"]:
            for i, finger in enumerate(self.hand.finger_names):
                self.create_subscription(WrenchStamped, f"{finger}/tip_wrench",
                                         lambda m, i=i: self._on_wrench(i, m), 10)
        self.create_subscription(JointTrajectory, "joint_targets", self._on_targets, 10)
        subscribe_any_durability(self, Bool, "estop", self._on_estop)
        self.cmd_pub = self.create_publisher(JointState, "actuator_commands", 10, **quiet_pub)
        self.state_pub = self.create_publisher(JointState, "controller/state", 10, **quiet_pub)
        self.tension_pub = self.create_publisher(JointState, "controller/tensions", 10,
                                                 **quiet_pub)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10, **quiet_pub)
        hand = self.hand
        self._encoders = {"command": JointStateEncoder(hand.servo_names),
                          "state": JointStateEncoder(hand.joint_names),
                          "tensions": JointStateEncoder(hand.tendon_names)}
        self.action_server = None
        if FollowJointTrajectory is None:
            self.get_logger().warning(
                "control_msgs is not installed: no ~/follow_joint_trajectory action "
                "(apt install ros-jazzy-control-msgs, or make setup without ROS 2); "
                "joint_targets work as before")
            return
        # The execute callback awaits a future the control updates complete, so goals
        # run on the same single-threaded executor as the loop and never block it.
        self.action_server = ActionServer(
            self, FollowJointTrajectory, "~/follow_joint_trajectory",
            execute_callback=self._execute_goal, goal_callback=self._on_goal_request,
            handle_accepted_callback=self._on_goal_accepted,
            cancel_callback=self._on_cancel_request)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # -- inputs --------------------------------------------------------------------------
    def _on_joint_states(self, data: bytes) -> None:
        # States queued behind this one (the node was late) are taken now, each one used,
        # so the update runs once, on the newest, instead of once per stale state.
        fresh = self._use_state(data)
        with self._js_sub.handle:
            while (taken := self._js_sub.handle.take_message(JointState, True)) is not None:
                fresh = self._use_state(taken[0]) or fresh
        if not fresh:
            return
        now = self._now()
        self.js_time = now
        if self._states_went_back:  # the simulator was reset: act before /clock says so
            self._states_went_back = False
            self._restart(now)
        # Update as soon as a fresh state is in (at most at `rate`): the timer's phase
        # against the simulator's publishing would otherwise add up to a period of state
        # age to the loop delay, and at 80 rad/s that makes the fingers oscillate.
        if self._due(now, 0.75):
            self._tick(now)

    def _use_state(self, data: bytes) -> bool:
        """Take one serialized joint state into q, qd; False if it was refused."""
        try:
            msg = self._decoder.decode(data)
        except DecodeError as exc:
            self._warn(f"joint_states: cannot decode ({exc}): ignored")
            return False
        pos, vel = msg.position, msg.velocity
        count = len(msg.names)
        if len(pos) != count or (len(vel) and len(vel) != count):
            self._warn("joint_states: names, positions and velocities differ in length")
            return False
        if self._layout is None or self._layout[0] is not msg.names:
            self._layout = self._map_names(msg.names)
        _, to, frm, whole = self._layout
        q, qd = self._spare
        if whole:  # every joint, in the hand's order: no indexing
            q[:] = pos
            if len(vel):
                qd[:] = vel
            else:
                qd.fill(0.0)
        else:
            if self.q is None:
                q.fill(np.nan)
                qd.fill(0.0)
            else:
                q[:], qd[:] = self.q, self.qd
            q[to] = pos[frm]
            qd[to] = vel[frm] if len(vel) else 0.0
        # one sum each: NaN or inf anywhere (or a joint never given) makes it non-finite
        if not (math.isfinite(q.sum()) and math.isfinite(qd.sum())):
            self._warn("joint_states: NaN, infinite or missing joint positions: ignored")
            return False
        if self.q is None:
            self.q, self.qd = q.copy(), qd.copy()
        else:
            self._spare = (self.q, self.qd)
            self.q, self.qd = q, qd
        stamp = msg.sec * 1_000_000_000 + msg.nanosec
        self._states_went_back |= stamp < self._last_state_stamp
        self._last_state_stamp = stamp
        self.received += 1
        return True

    def _map_names(self, names: tuple[str, ...]
                   ) -> tuple[tuple[str, ...], np.ndarray, np.ndarray, bool]:
        """Where each named joint goes (hand index, message index); names the hand does
        not have are skipped (a publisher may add joints of its own)."""
        pairs = [(self._joint_index[n], k) for k, n in enumerate(names)
                 if n in self._joint_index]
        to = np.array([i for i, _ in pairs], dtype=int)
        frm = np.array([k for _, k in pairs], dtype=int)
        return names, to, frm, list(names) == self.hand.joint_names

    def _on_wrench(self, finger: int, msg: Any) -> None:
        f, t = msg.wrench.force, msg.wrench.torque
        w = np.array([f.x, f.y, f.z, t.x, t.y, t.z])
        self.tip_wrench[finger] = w if np.all(np.isfinite(w)) else 0.0

    def _on_targets(self, msg: JointTrajectory) -> None:
        if self.q is None:
            self._warn("joint_targets before any joint state: ignored")
            return
        try:
            self.follower.set(self._now(), _start(msg), msg.joint_names, _points(msg.points))
        except TrajectoryRejected as exc:
            self._warn(f"ignoring joint_targets: {exc}", key="targets")
            return
        if self.follower.clamped:
            self._warn("joint_targets clamped to the joint limits: "
                       + ", ".join(self.follower.clamped[:6]), key="clamped")
        goal = self._goal
        if goal is not None and np.isin(goal.state.joints,
                                        [self._joint_index[n] for n in msg.joint_names]).any():
            self._end_goal(goal.state.abort(INVALID_GOAL, "pre-empted by a message on "
                                            "joint_targets for the goal's joints"))

    def _on_estop(self, msg: Bool) -> None:
        stop = bool(msg.data)
        if stop != self.estopped:
            self.get_logger().warning("ESTOP: not commanding" if stop else
                                      "estop released: holding the present posture")
        self.estopped = stop
        if stop and self._goal is not None:
            self._end_goal(self._goal.state.abort(INVALID_GOAL, "aborted: estop"))
        if not stop and self.q is not None:
            self.follower.hold(self.q, self._now())
            self.ctl.reset()

    # -- FollowJointTrajectory -----------------------------------------------------------
    def _check(self, goal: Any) -> CheckedGoal:
        """Whether the goal can start now (GoalRejected with its error code if not)."""
        if self.estopped:
            raise GoalRejected(INVALID_GOAL, "estop is active")
        if self.q is None:
            raise GoalRejected(INVALID_GOAL, "no joint states yet")
        traj = goal.trajectory
        return check_goal(
            self.follower, self._now(), _start(traj), traj.joint_names, _points(traj.points),
            self.defaults, _tolerances(goal.path_tolerance), _tolerances(goal.goal_tolerance),
            _seconds(goal.goal_time_tolerance),
            multi_dof_joints=len(goal.multi_dof_trajectory.joint_names))

    def _on_goal_request(self, goal: Any) -> GoalResponse:
        """Accept a goal that can start now; as joint_trajectory_controller, one that
        cannot is rejected (the log says why, with its error code)."""
        try:
            checked = self._check(goal)
        except GoalRejected as exc:
            self._warn(f"rejected a follow_joint_trajectory goal "
                       f"({CODE_NAMES[exc.error_code]}): {exc}", key="goal")
            return GoalResponse.REJECT
        self._checked = (goal, checked)
        return GoalResponse.ACCEPT

    def _on_goal_accepted(self, handle: ServerGoalHandle) -> None:
        """Start the goal at once, pre-empting (aborting) the one before."""
        goal = handle.request
        checked = self._checked[1] if self._checked and self._checked[0] is goal else None
        self._checked = None
        result: Future = Future()
        self._results[_goal_key(handle)] = result
        handle.execute()  # EXECUTING first: only an executing goal can be aborted
        if self._goal is not None:
            self._end_goal(self._goal.state.abort(INVALID_GOAL, "pre-empted by a new goal"))
        traj = goal.trajectory
        try:
            checked = checked or self._check(goal)  # the goal callback checked it already
            end_time = self.follower.set(self._now(), _start(traj), traj.joint_names,
                                         _points(traj.points))
        except (GoalRejected, TrajectoryRejected) as exc:
            code = exc.error_code if isinstance(exc, GoalRejected) else INVALID_GOAL
            self._finish(handle, result, Outcome("aborted", code, str(exc)))
            return
        state = GoalState(list(traj.joint_names), checked.joints, end_time,
                          checked.tolerances)
        self._goal = _Goal(handle, state, result)
        if checked.clamped:
            self._warn("follow_joint_trajectory goal clamped to the joint limits: "
                       + ", ".join(checked.clamped[:6]), key="clamped")
        self.get_logger().info(f"executing a follow_joint_trajectory goal on "
                               f"{len(state.names)} joints, its last point in "
                               f"{state.end_time - self._now():.3f} s")

    async def _execute_goal(self, handle: ServerGoalHandle) -> Any:
        """Wait, without blocking the executor, for the control updates to end the goal."""
        return await self._results.pop(_goal_key(handle))

    def _on_cancel_request(self, handle: ServerGoalHandle) -> CancelResponse:
        goal = self._goal
        if goal is None or goal.handle is not handle or not goal.state.active:
            return CancelResponse.REJECT
        # ended on the next update: rclpy makes it CANCELING after this returns
        goal.state.request_cancel()
        if self.q is not None:
            self.follower.stop(self.q, self._now(), goal.state.joints)
        return CancelResponse.ACCEPT

    def _end_goal(self, outcome: Outcome | None) -> None:
        """End the active goal with `outcome` (None: it had ended already)."""
        goal = self._goal
        if outcome is not None and goal is not None:
            self._goal = None
            self._finish(goal.handle, goal.result, outcome)

    def _finish(self, handle: ServerGoalHandle, result: Future, outcome: Outcome) -> None:
        """Give a goal its terminal state and its execution its result."""
        try:
            if outcome.status == "succeeded":
                handle.succeed()
            elif outcome.status == "canceled":
                handle.canceled()
            else:
                handle.abort()
        except _rclpy.RCLError as exc:  # a transition rcl refuses must not stop the loop
            self.get_logger().error(f"follow_joint_trajectory goal: {exc}")
        result.set_result(FollowJointTrajectory.Result(error_code=outcome.error_code,
                                                       error_string=outcome.error_string))
        if outcome.error_code:
            self.get_logger().warning(f"follow_joint_trajectory goal {outcome.status} "
                                      f"({CODE_NAMES[outcome.error_code]}): "
                                      f"{outcome.error_string}")
        else:
            self.get_logger().info(f"follow_joint_trajectory goal {outcome.status}")

    def _judge_goal(self, now: float, ref: Any) -> None:
        goal = self._goal
        state = goal.state
        outcome = state.update(now, ref.position, ref.velocity, ref.acceleration, self.q,
                               self.qd)
        if outcome is not None:
            if outcome.error_code:  # a tolerance violated: stay where the hand is
                self.follower.stop(self.q, now, state.joints)
            self._end_goal(outcome)
        elif now - goal.last_feedback >= 1.0 / self.p["action_monitor_rate"]:
            goal.last_feedback = now
            goal.handle.publish_feedback(self._feedback(state, now))

    def _feedback(self, state: GoalState, now: float) -> Any:
        sec, nanosec = divmod(int(now * 1e9), 1_000_000_000)
        fb = FollowJointTrajectory.Feedback(joint_names=state.names)
        fb.header.stamp = Time(sec=sec, nanosec=nanosec)
        fb.desired = JointTrajectoryPoint(positions=state.desired.tolist(),
                                          velocities=state.desired_velocity.tolist(),
                                          accelerations=state.desired_acceleration.tolist())
        fb.actual = JointTrajectoryPoint(positions=state.actual.tolist(),
                                         velocities=state.actual_velocity.tolist())
        fb.error = JointTrajectoryPoint(
            positions=(state.desired - state.actual).tolist(),
            velocities=(state.desired_velocity - state.actual_velocity).tolist())
        return fb

    # -- loop ----------------------------------------------------------------------------
    def _on_timer(self) -> None:
        """The loop's floor: an update when joint states did not come for 1.5 periods
        (they stopped or are late), so stale states and estop are acted on regardless."""
        self._tick(self._now())

    def _due(self, now: float, periods: float) -> bool:
        """At least `periods` loop periods since the last update (or the clock went back,
        as when the simulator is reset)."""
        if self.last_period_time is None:
            return True
        elapsed = now - self.last_period_time
        return elapsed < 0 or elapsed >= periods * self._period

    def _restart(self, now: float) -> None:
        """Time went back (a simulator reset, seen on the node clock or in the joint
        states' stamps): every plan and goal is on the old timeline; hold where the hand
        is now."""
        if self._goal is not None:
            self._end_goal(self._goal.state.abort(INVALID_GOAL,
                                                  "the clock went back (simulator reset)"))
        if self.q is not None:
            self.follower.hold(self.q, now)

    def _tick(self, now: float) -> None:
        went_back = self.last_period_time is not None and now < self.last_period_time
        dt = 0.0 if self.last_period_time is None else max(now - self.last_period_time, 0.0)
        self.last_period_time = now
        self._floor.reset()
        if went_back:
            self._restart(now)
        goal = self._goal
        if goal is not None and goal.state.cancel_requested:
            self._end_goal(goal.state.cancel())
        if self.estopped:
            self.state = "estop: not commanding"
            return
        if self.q is None:
            self.state = "waiting for joint states"
            return
        if not self.follower.plans:
            self.follower.hold(self.q, now)
        age = now - self.js_time
        sec, nanosec = divmod(int(now * 1e9), 1_000_000_000)
        if age > self.p["joint_state_timeout"]:
            self.state = (f"stale joint states ({1000 * age:.0f} ms old): holding the last "
                          "command")
            self._warn(self.state, key="stale")
            held = self.ctl.hold()
            if held is not None:
                self.cmd_pub.publish(self._encoders["command"].encode(
                    sec, nanosec, held, _EMPTY, _EMPTY))
            return
        ref = self.follower.sample(now)
        out = self.ctl.update(self.q, self.qd, ref.position, ref.velocity, ref.acceleration,
                              ref.effort, self.tip_wrench, dt=max(dt, self._period))
        self.last_output = out
        self.state = "running"
        self.updates += 1
        enc = self._encoders
        self.cmd_pub.publish(enc["command"].encode(sec, nanosec, out.servo_positions,
                                                   _EMPTY, _EMPTY))
        self.state_pub.publish(enc["state"].encode(sec, nanosec, out.error,
                                                   ref.velocity - self.qd,
                                                   np.nan_to_num(out.residual)))
        self.tension_pub.publish(enc["tensions"].encode(sec, nanosec, out.motor_tensions,
                                                        _EMPTY, out.tensions))
        if self._goal is not None:
            self._judge_goal(now, ref)

    def _warn(self, text: str, key: str = "input") -> None:
        """A warning at most once per THROTTLE seconds (wall time) for each kind."""
        now = time.monotonic()
        if now - self._warned.get(key, -1e18) >= THROTTLE:
            self._warned[key] = now
            self.get_logger().warning(text)

    def _measured_values(self) -> list[tuple[str, str]]:
        """The latest measured tensions and drum angles, against the last command."""
        for topic, sub in self._measured_subs.items():
            data = _take_latest(sub)
            if data is not None:
                self._measured[topic] = data
        values = []
        data = self._measured.get("tendon_forces")
        try:
            if data is not None:
                tendons = JointStateDecoder().decode(data)
                values.append(("measured_max_tension_N",
                               f"{float(np.max(tendons.effort, initial=0.0)):.2f}"))
            data = self._measured.get("actuator_states")
            held = self.ctl.hold()
            if data is not None and held is not None:
                servos = JointStateDecoder().decode(data)
                index = {n: k for k, n in enumerate(servos.names)}
                pairs = [(held[i], servos.position[index[n]])
                         for i, n in enumerate(self.hand.servo_names)
                         if n in index and index[n] < len(servos.position)]
                if pairs:
                    lag = max(abs(c - m) for c, m in pairs)
                    values.append(("max_drum_lag_rad", f"{lag:.4f}"))
        except DecodeError as exc:
            values.append(("measured", f"cannot decode: {exc}"))
        return values

    def _diagnose(self) -> None:
        out = self.last_output
        residual = float(np.nanmax(np.abs(out.residual), initial=0.0)) if out else 0.0
        level = DiagnosticStatus.OK if self.state == "running" else DiagnosticStatus.WARN
        message = self.state
        if self.state == "running" and residual > 1e-3:
            level, message = DiagnosticStatus.WARN, f"running; targets need " \
                f"{residual:.4f} N m more than tendons can give"
        goal = self._goal
        values = [("state", self.state), ("mode", self.p["mode"]),
                  ("estop", str(self.estopped).lower()),
                  ("max_residual_Nm", f"{residual:.5f}"),
                  ("joint_states_used", str(self.received)), ("updates", str(self.updates)),
                  ("goal", "none" if goal is None else
                   f"executing on {len(goal.state.names)} joints")]
        if out is not None:
            values += [("max_tension_N", f"{float(np.max(out.tensions, initial=0)):.2f}"),
                       ("max_error_rad", f"{float(np.max(np.abs(out.error))):.4f}"),
                       ("saturated_tendons", ", ".join(
                           n for n, s in zip(self.hand.tendon_names, out.saturated) if s))]
        values += self._measured_values()
        status = DiagnosticStatus(level=level, name=f"{self.get_name()}: controller",
                                  message=message, hardware_id=self.hand.name)
        status.values = [KeyValue(key=k, value=v) for k, v in values]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(array)


def main(argv: list[str] | None = None) -> int:
    return run_node(ControllerNode, executable="controller_node", description=__doc__,
                    argv=argv)


if __name__ == "__main__":
    raise SystemExit(main())
