"""The servo bridge node: the real hand's Futaba bus on the same topics as hand_sim.

Subscribes actuator_commands (servo drum angle targets, rad) and estop (std_msgs/Bool);
publishes actuator_states (measured drum angle, speed, torque), tendon_forces (estimated
excursion and tension), joint_states (estimated angles from the tendon excursions) in the
node's namespace (/hand by default), and /diagnostics (one status per servo and one for
the bus). The bus runs in its own thread, as fast as the bus allows (or at `rate`).
"""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np

import hand_runtime as rt
from hand_runtime.estop import subscribe_any_durability
from hand_description import load_hand
from hand_runtime.command_validation import CommandValidator, StampOrder, check_command_message
from hand_runtime.fixed_layout_encoders import JointStateEncoder
from hand_servo_bridge import protocol as p
from hand_servo_bridge.bridge import BridgeConfig, BridgeCore, Level
from hand_servo_bridge.bus import ServoBus
from hand_servo_bridge.servo_map import ServoMap, load_servo_map


def open_bus(params: dict[str, Any], servo_map: ServoMap) -> ServoBus:
    """The transport the parameters name (a bus that cannot open yet is retried)."""
    if params["transport"] == "can":
        from hand_servo_bridge.can_bus import CanServoBus

        options: dict[str, Any] = {}
        if params["can_interface"] == "slcan":
            options["tty_baudrate"] = 115200
        if params["can_interface"] == "socketcand":
            options.update(host=params["can_host"], port=int(params["can_port"]),
                           tcp_tune=True)
        if params["can_interface"] == "udp_multicast":
            raise ValueError("udp_multicast is not allowed: it leaves loopback")
        return CanServoBus.from_config(
            servo_map.segments, params["can_interface"], params["can_channel"],
            fd=params["can_fd"], bitrate=params["can_bitrate"] or None, options=options)
    if params["transport"] == "serial":
        from hand_servo_bridge.serial_bus import SerialServoBus

        ports = [s.strip() for s in params["serial_ports"].split(",") if s.strip()]
        if len(ports) != len(servo_map.segments):
            raise ValueError(f"serial_ports needs one port per segment "
                             f"({len(servo_map.segments)}), got {len(ports)}")
        return SerialServoBus(dict(zip(servo_map.segments, ports)), servo_map.baud,
                              servo_map.return_delay_index)
    raise ValueError(f"transport must be can or serial, got {params['transport']!r}")


class BridgeNode(rt.Node):
    PARAMETERS = [
        rt.ParameterSpec("preset", "pupin", "hand preset (hand_description) or YAML file"),
        rt.ParameterSpec("servo_map", "", "servo map YAML (default: hand_bringup's "
                         "config/servo_map.yaml): segment, id, sign, zero, drum_radius"),
        rt.ParameterSpec("transport", "can", "can (forearm gateway over python-can) or "
                         "serial (RS-485 adapters, one per segment)"),
        rt.ParameterSpec("can_interface", "socketcan", "python-can interface: socketcan, "
                         "slcan, pcan, kvaser, socketcand, virtual, ..."),
        rt.ParameterSpec("can_channel", "can0", "python-can channel (slcan: the tty path)"),
        rt.ParameterSpec("can_host", "127.0.0.1", "socketcand: server host"),
        rt.ParameterSpec("can_port", 29536, "socketcand: server TCP port"),
        rt.ParameterSpec("can_fd", False, "CAN-FD bus: 64-byte frames"),
        rt.ParameterSpec("can_bitrate", 0, "nominal bit rate to set, bit/s (0: as set up)"),
        rt.ParameterSpec("serial_ports", "", "transport serial: comma-separated ports in "
                         "segment order, e.g. /dev/ttyUSB0,/dev/ttyUSB1"),
        rt.ParameterSpec("rate", 0.0, "bus cycles per second, Hz (0: as fast as the bus "
                         "allows)"),
        rt.ParameterSpec("torque_per_amp", 0.74, "calibrated servo torque constant, N*m/A "
                         "(tension = K_t * current / drum radius)"),
        rt.ParameterSpec("drum_inertia", 0.005, "rotor, gearbox and drum inertia at the "
                         "drum, kg*m^2: its share of the current is not tendon tension"),
        rt.ParameterSpec("drum_damping", 0.178, "viscous drag of the drum, N*m*s/rad "
                         "(calibrated free-running: current vs speed, no tendon)"),
        rt.ParameterSpec("drum_friction", 0.0, "Coulomb drag of the gearbox, N*m"),
        rt.ParameterSpec("estop_mode", "off", "what estop does: off (limp) or brake"),
        rt.ParameterSpec("watchdog", 0.5, "s without actuator_commands before they are stale"),
        rt.ParameterSpec("watchdog_mode", "hold", "stale commands: hold (present position) "
                         "or brake"),
        rt.ParameterSpec("link_timeout", 0.1, "s to wait for a segment's answer, beyond two "
                         "full-hand line times (the batch on the line, then its own)"),
        rt.ParameterSpec("pipeline", -1, "batches kept queued at the gateway behind the one "
                         "on the line, 0-4: more keeps fast lines busy, each adds one batch's "
                         "line time to command latency (-1: enough for 12 ms of line time: "
                         "1 at 115200 bit/s, 4 at 460800)"),
        rt.ParameterSpec("link_lost_after", 0.5, "s without any answer from a segment before "
                         "its link counts as lost (a late answer is not a lost link)"),
        rt.ParameterSpec("max_consecutive_failures", 3, "failed polls in a row before a "
                         "servo is reported in error"),
        rt.ParameterSpec("error_window", 20, "polls per servo remembered for diagnostics"),
        rt.ParameterSpec("enable_on_start", True, "torque on at start (goal = present first)"),
        rt.ParameterSpec("diagnostics_period", 0.5, "s between /diagnostics messages"),
    ]

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("hand_servo_bridge", namespace="/hand", **kwargs)
        self.p = rt.declare_parameters(self, self.PARAMETERS)
        self.hand = load_hand(self.p["preset"])
        self.map = load_servo_map(self.p["servo_map"] or None)
        if not -1 <= int(self.p["pipeline"]) <= 4:
            raise ValueError("parameter pipeline must be -1 (chosen from the line time) or "
                             f"0-4 batches, got {self.p['pipeline']}")
        config = BridgeConfig(
            torque_per_amp=float(self.p["torque_per_amp"]),
            drum_inertia=float(self.p["drum_inertia"]), drum_damping=float(self.p["drum_damping"]),
            drum_friction=float(self.p["drum_friction"]), estop_mode=self.p["estop_mode"],
            watchdog_s=float(self.p["watchdog"]), watchdog_mode=self.p["watchdog_mode"],
            link_timeout_s=float(self.p["link_timeout"]),
            link_lost_after_s=float(self.p["link_lost_after"]),
            max_consecutive_failures=int(self.p["max_consecutive_failures"]),
            error_window=int(self.p["error_window"]),
            enable_on_start=bool(self.p["enable_on_start"]),
            pipeline=None if int(self.p["pipeline"]) == -1 else int(self.p["pipeline"]))
        if self.p["rate"] < 0:
            raise ValueError("parameter rate must be >= 0")
        self.bus = open_bus(self.p, self.map)
        self.core = BridgeCore(self.hand, self.map, self.bus, config)
        self.lock = threading.Lock()
        self.validator = CommandValidator(self.hand.servo_names, self.core.lower,
                                          self.core.upper)
        self.stamp_order = StampOrder()
        js = rt.msg_type("sensor_msgs/msg/JointState")
        self.pubs = {
            "joints": (self.create_publisher(js, "joint_states", 10),
                       JointStateEncoder(self.hand.joint_names)),
            "tendons": (self.create_publisher(js, "tendon_forces", 10),
                        JointStateEncoder(self.hand.tendon_names)),
            "servos": (self.create_publisher(js, "actuator_states", 10),
                       JointStateEncoder(self.hand.servo_names)),
        }
        self.diag_pub = self.create_publisher(
            rt.msg_type("diagnostic_msgs/msg/DiagnosticArray"), "/diagnostics", 10)
        self.create_subscription(js, "actuator_commands", self._on_command, 10)
        subscribe_any_durability(self, rt.msg_type("std_msgs/msg/Bool"), "estop", self._on_estop)
        self._levels: list[int] = []
        self._published = -1
        self._next_diag = 0.0
        self._last_diag = 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True, name="servo-bus")
        self._thread.start()
        self.get_logger().info(f"bridging {len(self.map.servos)} servos on "
                               f"{len(self.map.segments)} segments over {self.bus.description}")
        if getattr(self.bus, "open_error", ""):
            self.get_logger().error(f"{self.bus.open_error}: retrying every "
                                    f"{config.reopen_period_s} s")

    # -- inputs --------------------------------------------------------------------------
    def _on_command(self, msg: Any) -> None:
        cmd = check_command_message(msg, self.validator, self.stamp_order, self.get_logger())
        if cmd is None:
            return
        with self.lock:
            if self.core.estopped:
                self.get_logger().warning("estop active: ignoring actuator_commands",
                                          throttle_duration_sec=1.0)
                return
            self.core.command(np.asarray(cmd.indices), np.asarray(cmd.values, dtype=float))

    def _on_estop(self, msg: Any) -> None:
        with self.lock:
            if bool(msg.data) != self.core.estopped:
                self.get_logger().warning(
                    f"ESTOP: torque {self.core.config.estop_mode}" if msg.data else
                    "estop released: holding the present position")
            self.core.set_estop(bool(msg.data))

    # -- the bus thread ------------------------------------------------------------------
    def _run(self) -> None:
        period = 1.0 / self.p["rate"] if self.p["rate"] > 0 else 0.0
        next_time = time.monotonic()
        while not self._stop.is_set():
            with self.lock:
                ok = self.core.cycle()
                events, self.core.events = self.core.events, []
            for level, message in events:  # once each: a link lost, a recovery
                (self.get_logger().warning if level == "warn" else self.get_logger().info)(message)
            if not rt.ok():  # the context is shutting down (SIGINT): publish nothing more
                return
            try:
                if ok:
                    self._publish_state()
                else:
                    self.get_logger().error(f"servo bus down: {self.core.bus_error}; "
                                            "reopening", throttle_duration_sec=2.0)
                    time.sleep(0.05)
                self._maybe_diagnose()
            except Exception:  # noqa: BLE001 - publishing raced the shutdown of the context
                if rt.ok():
                    raise
                return
            if period:
                next_time += period
                delay = next_time - time.monotonic()
                if delay > 0:
                    self._stop.wait(delay)
                else:
                    next_time = time.monotonic()

    def _publish_state(self) -> None:
        core = self.core
        if any(st.read_at < 0 for st in core.states):
            return  # no estimate before every servo has answered once (diagnostics: stale)
        if core.estimates == self._published:
            return  # the bus cycled faster than the estimator runs: nothing new yet
        self._published = core.estimates
        # Stamped with when the servos were read (core.sampled_at, monotonic), not now: the
        # estimate is of the hand as it was then, 1-2 bus cycles ago.
        age = max(0.0, time.monotonic() - core.sampled_at) if np.isfinite(core.sampled_at) \
            else 0.0
        sec, nanosec = divmod(self.get_clock().now().nanoseconds - int(age * 1e9),
                              1_000_000_000)
        readouts = {
            "joints": (core.q, core.qd, core.joint_efforts),
            "tendons": (core.excursions, core.excursion_rates, core.tensions),
            "servos": (np.nan_to_num(core.output_angles()), core.output_speeds(),
                       core.servo_torques()),
        }
        for key, (pub, encoder) in self.pubs.items():
            pub.publish(encoder.encode(sec, nanosec, *readouts[key]))

    def _maybe_diagnose(self) -> None:
        now = time.monotonic()
        levels = [int(self.core.servo_level(i, now)[0]) for i in range(len(self.map.servos))]
        changed = levels != self._levels and now - self._last_diag >= 0.1  # at most 10 Hz
        if now < self._next_diag and not changed:
            return
        self._levels, self._last_diag = levels, now
        self._next_diag = now + self.p["diagnostics_period"]
        self.diag_pub.publish(self._diagnostics(now))

    def _diagnostics(self, now: float) -> Any:
        status_cls = rt.msg_type("diagnostic_msgs/msg/DiagnosticStatus")
        kv = rt.msg_type("diagnostic_msgs/msg/KeyValue")
        core, name = self.core, self.get_name()
        statuses = []
        rate = 1.0 / core.cycle_period if core.cycle_period > 0 else 0.0
        bus_level = Level.ERROR if core.bus_state != "open" else Level.OK
        statuses.append(status_cls(
            level=int(bus_level), name=f"{name}: bus", hardware_id=self.bus.description,
            message="open" if core.bus_state == "open" else f"down: {core.bus_error}",
            values=[kv(key=k, value=str(v)) for k, v in (
                ("state", core.bus_state), ("reopens", core.bus_reopens),
                ("cycles", core.cycles), ("cycle_rate_Hz", f"{rate:.1f}"),
                ("pipeline", core.pipeline), ("links_lost", core.links_lost),
                ("estop", str(core.estopped).lower()))]))
        for i, (mount, st) in enumerate(zip(core.map.servos, core.states)):
            level, message = core.servo_level(i, now)
            torque = "unknown" if st.torque is None else p.TorqueMode(st.torque).name.lower()
            statuses.append(status_cls(
                level=int(level), name=f"{name}: {mount.name}", message=message,
                hardware_id=f"segment {mount.segment} id {mount.servo_id}",
                values=[kv(key=k, value=v) for k, v in (
                    ("temperature_degC", f"{st.temperature:.0f}"),
                    ("voltage_V", f"{st.voltage:.2f}"), ("current_A", f"{st.current:.3f}"),
                    ("flags", f"0x{st.flags:02X}"), ("torque", torque),
                    ("timeouts", str(st.timeouts)), ("corrupt", str(st.corrupt)),
                    ("link_lost", str(st.link_lost)),
                    ("consecutive_failures", str(st.consecutive_failures)),
                    ("age_s", f"{now - st.read_at:.3f}" if st.read_at >= 0 else "inf"),
                    ("bus", core.bus_state))]))
        array = rt.msg_type("diagnostic_msgs/msg/DiagnosticArray")(status=statuses)
        array.header.stamp = self.get_clock().now().to_msg()
        return array

    def destroy_node(self) -> Any:
        # Also called after a failed __init__ (bad parameters): only what exists.
        if hasattr(self, "_thread"):
            self._stop.set()
            self._thread.join(timeout=2.0)
        if hasattr(self, "bus"):
            self.bus.close()
        return super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    return rt.run_node(BridgeNode, executable="bridge_node", description=__doc__, argv=argv)


if __name__ == "__main__":
    raise SystemExit(main())
