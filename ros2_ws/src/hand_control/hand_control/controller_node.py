"""The computed-torque tendon controller node: joint targets in, servo drum angles out.

Subscribes /hand/joint_states, /hand/tendon_forces, /hand/<finger>/tip_wrench,
/hand/joint_targets (trajectory_msgs/JointTrajectory; a single point is a set point,
approached within max_velocity and max_acceleration; a point's `effort` is a
feed-forward joint torque, N m, e.g. the squeeze of a grasp) and /hand/estop. Publishes
/hand/actuator_commands (drum angles), /hand/controller/state (JointState per joint:
position = tracking error rad, velocity = its rate rad/s, effort = torque the tendons
cannot give, N m), /hand/controller/tensions (JointState per tendon: effort = allocated
joint-side tension N, position = motor-side tension N) and /diagnostics.

Safety: targets are clamped to the joint limits; joint states older than
joint_state_timeout make it hold the last command (WARN on /diagnostics); while
/hand/estop is true nothing is commanded, and on release it holds where the hand is; bad
targets (NaN, unknown names, wrong lengths, non-increasing times) are refused with a
rate-limited warning.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

import hand_runtime as rt
from hand_runtime.estop import subscribe_any_durability
from hand_control.controller import MODES, TendonController
from hand_control.trajectory import TrajectoryFollower, TrajectoryPoint, TrajectoryRejected
from hand_description import HandModel, load_hand

THROTTLE = 1.0  # s between repeats of one kind of warning


def _seconds(stamp: Any) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


class ControllerNode(rt.Node):
    PARAMETERS = [
        rt.ParameterSpec("preset", "pupin", "hand preset (pupin, dexterous17, human22) or a "
                         "parameter YAML file"),
        rt.ParameterSpec("mjcf", "", "path to any MJCF hand (overrides preset)"),
        rt.ParameterSpec("rate", 250.0, "control loop rate on the node's clock, Hz"),
        rt.ParameterSpec("mode", "computed_torque", f"control law: {', '.join(MODES)} "
                         "(pd: PD + gravity + return-spring baseline)"),
        rt.ParameterSpec("frequency", 80.0, "closed-loop natural frequency of each joint, "
                         "rad/s (K_p = w^2, K_d = 2 zeta w)"),
        rt.ParameterSpec("damping_ratio", 1.0, "closed-loop damping ratio zeta"),
        rt.ParameterSpec("approach_speed", 8.0, "largest speed, rad/s, at which the "
                         "feedback closes a tracking error (a step is approached at this "
                         "speed, within what the 5 rad/s drums can wind)"),
        rt.ParameterSpec("approach_lead", 0.5, "fraction, 0..1, of that catch-up speed the "
                         "drums lead by (their servo lag times the cable speed it asks for)"),
        rt.ParameterSpec("min_tension", 0.2, "least tendon tension, N (keeps cables taut)"),
        rt.ParameterSpec("max_tension", 0.0, "most tendon tension, N (0: the rated tension "
                         "of the hand, 89 N on the Pupin hand; never above it)"),
        rt.ParameterSpec("servo_lag", -1.0, "position servo ramp lag to lead by, s (-1: "
                         "from the model's servo gains)"),
        rt.ParameterSpec("compensate_tip_wrench", False, "subtract J^T F of the measured "
                         "fingertip wrenches (for known payloads; off for grasping, where "
                         "the contact force is the squeeze itself)"),
        rt.ParameterSpec("joint_state_timeout", 0.05, "joint states older than this, s, "
                         "make the controller hold its last command"),
        rt.ParameterSpec("max_velocity", 3.0, "joint speed limit of set-point approaches, rad/s"),
        rt.ParameterSpec("max_acceleration", 40.0, "joint acceleration limit of set-point "
                         "approaches, rad/s^2"),
        rt.ParameterSpec("max_effort", 0.2, "feed-forward joint torque limit, N m"),
        rt.ParameterSpec("diagnostics_period", 1.0, "seconds between /diagnostics messages"),
    ]

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("hand_control", namespace=kwargs.pop("namespace", "/hand"), **kwargs)
        self.p = rt.declare_parameters(self, self.PARAMETERS)
        if not self.p["rate"] > 0:
            raise ValueError(f"parameter rate must be > 0 Hz, got {self.p['rate']}")
        if not self.p["joint_state_timeout"] > 0:
            raise ValueError("parameter joint_state_timeout must be > 0 s")
        self.hand = self._load_hand()
        lag = self.p["servo_lag"]
        self.ctl = TendonController(
            self.hand, mode=self.p["mode"], frequency=self.p["frequency"],
            damping_ratio=self.p["damping_ratio"], min_tension=self.p["min_tension"],
            approach_speed=self.p["approach_speed"], approach_lead=self.p["approach_lead"],
            max_tension=self.p["max_tension"] or None, servo_lag=None if lag < 0 else lag,
            compensate_tip_wrench=self.p["compensate_tip_wrench"])
        lo, hi = self.hand.joint_limits.T
        self.follower = TrajectoryFollower(self.hand.joint_names, lo, hi,
                                           self.p["max_velocity"], self.p["max_acceleration"],
                                           self.p["max_effort"])
        self._joint_index = {n: i for i, n in enumerate(self.hand.joint_names)}
        self.q = self.qd = None
        self.js_time: float | None = None
        self.tip_wrench = np.zeros((len(self.hand.finger_names), 6))
        self.tendon_tension: np.ndarray | None = None
        self.estopped = False
        self.state = "waiting for joint states"
        self.last_output = None
        self._warned: dict[str, float] = {}
        self.last_period_time: float | None = None
        self._wire()
        self.create_timer(1.0 / self.p["rate"], self._on_timer)
        self.create_timer(self.p["diagnostics_period"], self._diagnose)
        self.get_logger().info(
            f"controlling '{self.hand.name}' ({self.p['mode']}, {self.p['frequency']:g} rad/s, "
            f"{self.p['rate']:g} Hz, tensions {self.ctl.allocator.f_min[0]:g}.."
            f"{self.ctl.f_max:g} N)")

    def _load_hand(self) -> HandModel:
        if self.p["mjcf"]:
            return HandModel.from_mjcf(self.p["mjcf"])
        return load_hand(self.p["preset"])

    def _wire(self) -> None:
        js = rt.msg_type("sensor_msgs/msg/JointState")
        self.create_subscription(js, "joint_states", self._on_joint_states, 10)
        self.create_subscription(js, "tendon_forces", self._on_tendons, 10)
        wrench = rt.msg_type("geometry_msgs/msg/WrenchStamped")
        for i, finger in enumerate(self.hand.finger_names):
            self.create_subscription(wrench, f"{finger}/tip_wrench",
                                     lambda m, i=i: self._on_wrench(i, m), 10)
        self.create_subscription(rt.msg_type("trajectory_msgs/msg/JointTrajectory"),
                                 "joint_targets", self._on_targets, 10)
        subscribe_any_durability(self, rt.msg_type("std_msgs/msg/Bool"), "estop", self._on_estop)
        self.cmd_pub = self.create_publisher(js, "actuator_commands", 10)
        self.state_pub = self.create_publisher(js, "controller/state", 10)
        self.tension_pub = self.create_publisher(js, "controller/tensions", 10)
        self.diag_pub = self.create_publisher(
            rt.msg_type("diagnostic_msgs/msg/DiagnosticArray"), "/diagnostics", 10)
        self._js = js

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # -- inputs --------------------------------------------------------------------------
    def _on_joint_states(self, msg: Any) -> None:
        names, pos, vel = list(msg.name), np.asarray(msg.position, float), \
            np.asarray(msg.velocity, float)
        n = self.hand.n_joints
        if len(names) != len(pos) or (len(vel) and len(vel) != len(pos)):
            self._warn("joint_states: names, positions and velocities differ in length")
            return
        q = np.full(n, np.nan) if self.q is None else self.q.copy()
        qd = np.zeros(n) if self.qd is None else self.qd.copy()
        idx = [self._joint_index.get(name, -1) for name in names]
        for k, i in enumerate(idx):
            if i >= 0:
                q[i] = pos[k]
                qd[i] = vel[k] if len(vel) else 0.0
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            self._warn("joint_states: NaN, infinite or missing joint positions: ignored")
            return
        self.q, self.qd, self.js_time = q, qd, self._now()
        # Update as soon as a fresh state is in (at most at `rate`): the timer's phase
        # against the simulator's publishing would otherwise add up to a period of state
        # age to the loop delay, and at 80 rad/s that makes the fingers oscillate.
        if self._due(self.js_time, 0.75):
            self._tick()

    def _on_tendons(self, msg: Any) -> None:
        if list(msg.name) == self.hand.tendon_names and len(msg.effort) == self.hand.n_tendons:
            self.tendon_tension = np.asarray(msg.effort, float)

    def _on_wrench(self, finger: int, msg: Any) -> None:
        f, t = msg.wrench.force, msg.wrench.torque
        w = np.array([f.x, f.y, f.z, t.x, t.y, t.z])
        self.tip_wrench[finger] = w if np.all(np.isfinite(w)) else 0.0

    def _on_targets(self, msg: Any) -> None:
        if self.q is None:
            self._warn("joint_targets before any joint state: ignored")
            return
        points = [TrajectoryPoint(_seconds(p.time_from_start), list(p.positions),
                                  list(p.velocities), list(p.accelerations), list(p.effort))
                  for p in msg.points]
        stamp = _seconds(msg.header.stamp)
        try:
            self.follower.set(self._now(), stamp if stamp > 0 else None, list(msg.joint_names),
                              points)
        except TrajectoryRejected as exc:
            self._warn(f"ignoring joint_targets: {exc}", key="targets")
            return
        if self.follower.clamped:
            self._warn("joint_targets clamped to the joint limits: "
                       + ", ".join(self.follower.clamped[:6]), key="clamped")

    def _on_estop(self, msg: Any) -> None:
        stop = bool(msg.data)
        if stop != self.estopped:
            self.get_logger().warning("ESTOP: not commanding" if stop else
                                      "estop released: holding the present posture")
        self.estopped = stop
        if not stop and self.q is not None:
            self.follower.hold(self.q, self._now())
            self.ctl.reset()

    # -- loop ----------------------------------------------------------------------------
    def _on_timer(self) -> None:
        """The loop's floor: runs an update when joint states did not (they stopped or
        are late), so stale states and estop are acted on at `rate` regardless."""
        if self._due(self._now(), 1.5):
            self._tick()

    def _due(self, now: float, periods: float) -> bool:
        """At least `periods` loop periods since the last update (or the clock went back,
        as when the simulator is reset)."""
        if self.last_period_time is None:
            return True
        elapsed = now - self.last_period_time
        return elapsed < 0 or elapsed >= periods / self.p["rate"]

    def _tick(self) -> None:
        now = self._now()
        dt = 0.0 if self.last_period_time is None else max(now - self.last_period_time, 0.0)
        self.last_period_time = now
        if self.estopped:
            self.state = "estop: not commanding"
            return
        if self.q is None:
            self.state = "waiting for joint states"
            return
        if not self.follower.plans:
            self.follower.hold(self.q, now)
        age = now - self.js_time
        if age > self.p["joint_state_timeout"]:
            self.state = (f"stale joint states ({1000 * age:.0f} ms old): holding the last "
                          "command")
            self._warn(self.state, key="stale")
            held = self.ctl.hold()
            if held is not None:
                self._publish_command(held)
            return
        ref = self.follower.sample(now)
        out = self.ctl.update(self.q, self.qd, ref.position, ref.velocity, ref.acceleration,
                              ref.effort, self.tip_wrench,
                              dt=max(dt, 1.0 / self.p["rate"]))
        self.last_output = out
        self.state = "running"
        self._publish_command(out.servo_positions)
        stamp = self.get_clock().now().to_msg()
        state = self._js(name=self.hand.joint_names, position=out.error,
                         velocity=ref.velocity - self.qd, effort=np.nan_to_num(out.residual))
        state.header.stamp = stamp
        self.state_pub.publish(state)
        tensions = self._js(name=self.hand.tendon_names, position=out.motor_tensions,
                            effort=out.tensions)
        tensions.header.stamp = stamp
        self.tension_pub.publish(tensions)

    def _publish_command(self, positions: np.ndarray) -> None:
        msg = self._js(name=self.hand.servo_names, position=np.asarray(positions, float))
        msg.header.stamp = self.get_clock().now().to_msg()
        self.cmd_pub.publish(msg)

    def _warn(self, text: str, key: str = "input") -> None:
        """A warning at most once per THROTTLE seconds (wall time) for each kind."""
        now = time.monotonic()
        if now - self._warned.get(key, -1e18) >= THROTTLE:
            self._warned[key] = now
            self.get_logger().warning(text)

    def _diagnose(self) -> None:
        status_cls = rt.msg_type("diagnostic_msgs/msg/DiagnosticStatus")
        kv = rt.msg_type("diagnostic_msgs/msg/KeyValue")
        out = self.last_output
        residual = float(np.nanmax(np.abs(out.residual), initial=0.0)) if out else 0.0
        level = status_cls.OK if self.state == "running" else status_cls.WARN
        message = self.state
        if self.state == "running" and residual > 1e-3:
            level, message = status_cls.WARN, f"running; targets need {residual:.4f} N m " \
                "more than tendons can give"
        values = [("state", self.state), ("mode", self.p["mode"]),
                  ("estop", str(self.estopped).lower()),
                  ("max_residual_Nm", f"{residual:.5f}")]
        if out is not None:
            values += [("max_tension_N", f"{float(np.max(out.tensions, initial=0)):.2f}"),
                       ("max_error_rad", f"{float(np.max(np.abs(out.error))):.4f}"),
                       ("saturated_tendons", ", ".join(
                           n for n, s in zip(self.hand.tendon_names, out.saturated) if s))]
        status = status_cls(level=level, name=f"{self.get_name()}: controller",
                            message=message, hardware_id=self.hand.name)
        status.values = [kv(key=k, value=v) for k, v in values]
        array = rt.msg_type("diagnostic_msgs/msg/DiagnosticArray")(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(array)


def main(argv: list[str] | None = None) -> int:
    return rt.run_node(ControllerNode, executable="controller_node", description=__doc__,
                       argv=argv)


if __name__ == "__main__":
    raise SystemExit(main())
