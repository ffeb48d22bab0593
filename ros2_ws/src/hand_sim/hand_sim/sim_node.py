"""The MuJoCo simulation node: steps the hand, publishes its state, takes servo commands.

Runs as node /hand/hand_sim: publishes joint_states, tendon_forces, actuator_states,
<finger>/tip_wrench (in its namespace, /hand by default), /tf, /clock and /diagnostics;
subscribes actuator_commands (servo drum angle targets) and estop; serves sim/reset
(std_srvs/Trigger), sim/pause (std_srvs/SetBool) and sim/release_object (std_srvs/Trigger:
with present:=true the scene's objects are held in place until then, or until
release_after). `-r __ns:=/left_hand` moves all of
it to /left_hand/... for a second hand. Stepping runs on the steady clock, so
use_sim_time:=true (for the node's own ROS time) never waits on the /clock it publishes.
"""

from __future__ import annotations

import math
import time
from typing import Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import SetBool, Trigger

from hand_description import HandModel, load_hand
from hand_runtime import ParameterSpec, declare_parameters, run_node
from hand_runtime.command_validation import CommandValidator, StampOrder, check_command_message
from hand_runtime.estop import subscribe_any_durability
from hand_sim.pacing import MAX_LAG_S, KeepUpMonitor, RealTimePacer
from hand_sim.scenes import SCENES, scene_objects
from hand_sim.simulation import HandSimulation
from hand_sim.state_messages import StateMessages
from hand_sim.timestep import physics_timestep


class SimNode(Node):
    # Read-only (as rclpy's ParameterDescriptor.read_only: `ros2 param describe` says so,
    # `ros2 param set` is refused): they shape the model and its rates at start.
    PARAMETERS = [
        ParameterSpec("preset", "pupin", "hand preset: pupin, dexterous17, human22, or a "
                      "parameter YAML file (read-only: set at start)", read_only=True),
        ParameterSpec("mjcf", "", "path to any MJCF hand (overrides preset); its joint, "
                      "tendon and actuator names appear on the topics (read-only)",
                      read_only=True),
        ParameterSpec("scene", "empty", f"objects: {', '.join(SCENES)}, or a YAML file "
                      "'objects: [{name, shape, size, pos, mass}]' (read-only)",
                      read_only=True),
        ParameterSpec("present", False, "hold the scene's objects in place (a weld to "
                      "the world, as a presenter holds an object out to the hand) until "
                      "sim/release_object is called or release_after; sim/reset holds "
                      "them again (false: objects are loose from the start; read-only)",
                      read_only=True),
        ParameterSpec("release_after", 0.0, "with present: release the objects at this "
                      "sim time, s (0: only when sim/release_object is called; "
                      "read-only)", read_only=True),
        ParameterSpec("physics_rate", 0.0, "physics steps per second of sim time, Hz (0: "
                      "the model's own timestep, 1 kHz on the presets; read-only)",
                      read_only=True),
        ParameterSpec("publish_rate", 250.0, "state topics per second of sim time, Hz "
                      "(read-only)", read_only=True),
        ParameterSpec("clock_rate", 0.0, "/clock messages per second of sim time, Hz "
                      "(0: every physics step; read-only)", read_only=True),
        ParameterSpec("tf_rate", 50.0, "/tf messages per second of sim time, Hz (0: off; "
                      "read-only)", read_only=True),
        ParameterSpec("real_time_factor", 1.0, "sim time per wall time (0: as fast as "
                      "possible); settable at run time", read_only=False),
        ParameterSpec("diagnostics_period", 1.0, "seconds of wall time between "
                      "/diagnostics messages (read-only)", read_only=True),
        ParameterSpec("frame_prefix", "auto", "prefix of every /tf and tip_wrench frame "
                      "but 'world', as robot_state_publisher's frame_prefix (auto: none "
                      "in /hand, '<namespace>/' in any other, e.g. 'left_hand/'; "
                      "read-only)", read_only=True),
        ParameterSpec("publish_clock", "auto", "publish /clock: true, false, or auto "
                      "(one sim per domain owns /clock: yield it to another sim already "
                      "publishing it whose name sorts first; read-only)", read_only=True),
    ]

    def __init__(self, **kwargs: Any) -> None:
        kwargs.setdefault("namespace", "/hand")
        super().__init__("hand_sim", **kwargs)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.p = declare_parameters(self, self.PARAMETERS)
        self.hand = self._load_hand()
        if not self.p["release_after"] >= 0:
            raise ValueError("parameter release_after must be >= 0 s of sim time (0: only "
                             f"on sim/release_object), got {self.p['release_after']}")
        if self.p["release_after"] > 0 and not self.p["present"]:
            self.get_logger().warning("release_after has no effect without present:=true "
                                      "(the objects are loose from the start)")
        self.sim = HandSimulation(self.hand, scene_objects(self.p["scene"], self.hand),
                                  scene=not self.p["mjcf"], present=self.p["present"])
        self._configure_rates()
        self._arm_release()
        self.validator = CommandValidator(self.hand.servo_names, self.sim.ctrl_lower,
                                          self.sim.ctrl_upper)
        self.stamp_order = StampOrder()
        self.out = StateMessages(self, self.hand, self.sim.tf_frames, self._frame_prefix())
        self._clock_note = ""
        self._wire_inputs()
        self.paused = False
        self._up = False  # until the first tick: start-up time is not sim time owed
        self.pacer = RealTimePacer(self.sim.timestep, 1.0 / self.p["publish_rate"],
                                   self.p["real_time_factor"])
        self.keep_up = KeepUpMonitor()
        if self.p["publish_clock"] not in ("auto", "true", "false"):
            raise ValueError("parameter publish_clock must be auto, true or false, got "
                             f"{self.p['publish_clock']!r}")
        self.out.clock_enabled = self.p["publish_clock"] != "false"
        self._sync_clock()
        self._tick_timer = self.create_timer(self._tick_period(), self._tick, clock=self._steady)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_timer(self.p["diagnostics_period"], self._diagnose, clock=self._steady)
        self.get_logger().info(
            f"simulating '{self.hand.name}' ({self.hand.n_joints} joints, "
            f"{self.hand.n_tendons} tendons, {len(self.hand.servo_names)} servos), "
            f"scene '{self.p['scene']}', physics {self.timestep.describe()}, "
            f"real-time factor {self.p['real_time_factor']:g}")

    # -- set-up --------------------------------------------------------------------------
    def _load_hand(self) -> HandModel:
        if self.p["mjcf"]:
            return HandModel.from_mjcf(self.p["mjcf"])
        return load_hand(self.p["preset"])

    def _configure_rates(self) -> None:
        if not self.p["publish_rate"] > 0:
            raise ValueError(f"parameter publish_rate must be > 0 Hz, got {self.p['publish_rate']}")
        if self.p["real_time_factor"] < 0:
            raise ValueError("parameter real_time_factor must be >= 0")
        # the model's own timestep unless physics_rate overrides it
        self.timestep = physics_timestep(self.sim.timestep, self.p["physics_rate"])
        self.sim.model.opt.timestep = self.timestep.seconds

        def every(rate: float) -> int:
            return max(1, round(self.timestep.rate / rate)) if rate > 0 else 1

        self.steps_per_publish = every(self.p["publish_rate"])
        self.steps_per_clock = every(self.p["clock_rate"])
        self.steps_per_tf = every(self.p["tf_rate"]) if self.p["tf_rate"] > 0 else 0
        self.steps = 0

    def _arm_release(self) -> None:
        """release_after: the sim time to let go of the presented objects (inf: never)."""
        due = self.p["release_after"]
        self._release_due = due if due > 0 and self.p["present"] else math.inf

    def _frame_prefix(self) -> str:
        prefix = self.p["frame_prefix"]
        if prefix != "auto":
            return prefix
        ns = self.get_namespace().strip("/")
        return "" if ns in ("", "hand") else f"{ns}/"

    def _arbitrate_clock(self) -> None:
        """publish_clock auto: /clock takes one publisher (every use_sim_time node would
        see time jump between two sims' timelines), so of several sims the one whose fully
        qualified name sorts first keeps it; the others stop, and take over if it goes."""
        mode = self.p["publish_clock"]
        if mode != "auto":
            return
        me = self.get_fully_qualified_name()
        try:
            infos = self.get_publishers_info_by_topic("/clock")
        except Exception as exc:  # noqa: BLE001 - a graph query failed: keep as we are
            self.get_logger().warning(f"cannot look up /clock publishers now: {exc}",
                                      throttle_duration_sec=10.0)
            return
        publishers = {f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                      for i in infos if i.node_name}  # "" until its node is announced
        others = sorted(publishers - {me})
        owner = next((o for o in others if o < me), None)
        enabled = owner is None
        if enabled != self.out.clock_enabled:
            self.get_logger().warning(
                f"/clock is published by {owner}: this sim stops publishing it "
                "(publish_clock:=true forces it)" if owner else
                "no other sim publishes /clock now: this sim publishes it")
        self.out.clock_enabled = enabled
        self._clock_note = f"yielded to {owner}" if owner else ""

    def _wire_inputs(self) -> None:
        self.create_subscription(JointState, "actuator_commands", self._on_command, 10)
        subscribe_any_durability(self, Bool, "estop", self._on_estop)
        self.create_service(Trigger, "sim/reset", self._on_reset)
        self.create_service(SetBool, "sim/pause", self._on_pause)
        self.create_service(Trigger, "sim/release_object", self._on_release)

    def _tick_period(self) -> float:
        return 1.0 / self.p["publish_rate"] if self.p["real_time_factor"] > 0 else 1e-6

    def _on_set_parameters(self, params: list[Any]) -> SetParametersResult:
        """real_time_factor and use_sim_time change at run time; the rest shape the model
        at start."""
        params = [p for p in params if p.name != "use_sim_time"]  # the node's own business
        for param in params:
            if param.name != "real_time_factor":
                return SetParametersResult(
                    successful=False, reason=f"{param.name} takes effect at start: restart the node")
            if param.value < 0:
                return SetParametersResult(successful=False,
                                           reason="real_time_factor must be >= 0")
        for param in params:
            self.p[param.name] = param.value
            self.pacer.real_time_factor = param.value
            self._sync_clock()
            self._restart_stats()
            self.destroy_timer(self._tick_timer)
            self._tick_timer = self.create_timer(self._tick_period(), self._tick,
                                                 clock=self._steady)
        return SetParametersResult(successful=True)

    # -- inputs --------------------------------------------------------------------------
    def _on_command(self, msg: Any) -> None:
        cmd = check_command_message(msg, self.validator, self.stamp_order, self.get_logger(),
                                    now_ns=round(self.sim.time * 1e9))
        if cmd is None:
            return
        if self.sim.estopped:
            self.get_logger().warning("estop active: ignoring actuator_commands",
                                      throttle_duration_sec=1.0)
            return
        self.sim.set_targets(cmd.indices, cmd.values)

    def _on_estop(self, msg: Any) -> None:
        if bool(msg.data) != self.sim.estopped:
            self.get_logger().warning("ESTOP: servos limp" if msg.data else "estop released")
        self.sim.set_estop(bool(msg.data))

    def _on_reset(self, request: Any, response: Any) -> Any:
        before_ns = round(self.sim.time * 1e9)
        self.sim.reset()
        self._arm_release()  # the objects are held again
        # Sim time restarts; commands are stamped on it only if this sim owns /clock.
        self.stamp_order.reset(clock_went_back_from_ns=before_ns if self.out.clock_enabled
                               else None)
        self.steps = 0
        self._sync_clock()
        self._restart_stats()  # sim time jumped back: the achieved factor starts over
        response.success, response.message = True, "simulation reset to its initial state"
        return response

    def _on_release(self, request: Any, response: Any) -> Any:
        response.success, response.message = self._release("sim/release_object")
        return response

    def _release(self, why: str) -> tuple[bool, str]:
        """Let go of the presented objects; (released anything, what happened)."""
        released = self.sim.release_objects()
        if not released:
            return False, ("nothing to release: no object is held (present:=false, or "
                           "already released)")
        message = f"released {', '.join(released)} at sim time {self.sim.time:.6f} s ({why})"
        self.get_logger().info(message)
        return True, message

    def _on_pause(self, request: Any, response: Any) -> Any:
        self.paused = bool(request.data)
        self._sync_clock()
        self._restart_stats()
        response.success = True
        response.message = "paused" if self.paused else "running"
        return response

    # -- stepping ------------------------------------------------------------------------
    def _sync_clock(self) -> None:
        """Anchor sim time to wall time (up, resume, reset, rate change)."""
        self.pacer.anchor(time.monotonic(), self.sim.time)

    def _restart_stats(self) -> None:
        self.keep_up.restart(time.monotonic(), self.sim.time)

    def _tick(self) -> None:
        if self.paused:
            return
        if not self._up:  # the node is up now: what start-up took is not owed
            self._up = True
            self._sync_clock()
            self._restart_stats()
        sim, out = self.sim, self.out
        drops = self.pacer.drops
        remaining = self.pacer.steps_due(time.monotonic(), sim.time)
        if self.pacer.drops != drops:
            self.get_logger().warning(
                f"sim time fell more than {MAX_LAG_S:g} s of wall time behind "
                f"(the process was not run, or the machine cannot keep up): "
                f"{self.pacer.dropped_s:.2f} s of sim time "
                "given up so far rather than replayed", throttle_duration_sec=10.0)
        per_state, per_tf, per_clock = self.steps_per_publish, self.steps_per_tf, self.steps_per_clock
        while remaining > 0:
            # Step straight to the next step whose state is published (in one call, which
            # MuJoCo runs in blocks); the /clock messages of the steps in between follow
            # at once, in order, as a tick's always did: the tick runs in a burst anyway.
            chunk = min(remaining, per_state - self.steps % per_state,
                        per_tf - self.steps % per_tf if per_tf else remaining)
            first = self.steps + 1
            sim.step(chunk)
            self.steps += chunk
            remaining -= chunk
            if out.clock_enabled:
                end, dt = sim.time, sim.timestep
                for k in range(first + (-first % per_clock), self.steps + 1, per_clock):
                    out.publish_clock(end - (self.steps - k) * dt)
            if self.steps % per_state == 0:
                out.publish_state(sim)
            if per_tf and self.steps % per_tf == 0:
                out.publish_tf(sim)
            if sim.time >= self._release_due - 1e-9:
                self._release_due = math.inf
                if sim.presented:
                    self._release(f"release_after {self.p['release_after']:g} s")

    def _diagnose(self) -> None:
        self._arbitrate_clock()
        now = time.monotonic()
        wanted = self.p["real_time_factor"]
        running = self._up and not self.paused
        behind = self.keep_up.window(now, self.sim.time, wanted, running)
        achieved = self.keep_up.achieved
        if behind:  # sustained: a single stall is caught up and never gets here
            self.get_logger().warning(
                f"cannot keep up: real-time factor {achieved:.2f} of {wanted:g} for "
                f"{self.keep_up.slow_windows * self.p['diagnostics_period']:g} s",
                throttle_duration_sec=10.0)
        lag = self.pacer.lag(now, self.sim.time) if running and wanted > 0 else 0.0
        self.out.publish_diagnostics(self.sim, achieved, wanted, self.paused, behind,
                                     lag=max(0.0, lag), dropped=self.pacer.dropped_s,
                                     clock_note=self._clock_note)


def main(argv: list[str] | None = None) -> int:
    return run_node(SimNode, executable="sim_node", description=__doc__, argv=argv)


if __name__ == "__main__":
    raise SystemExit(main())
