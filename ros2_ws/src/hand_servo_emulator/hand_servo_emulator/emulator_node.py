"""The servo-bus hardware emulator: the forearm gateway and 23 Futaba servos, with the hand
behind them simulated by hand_sim's MuJoCo plant.

transport can, `serve` slcan: an slcan CAN adapter on a pseudo-terminal at `link` (the
bridge opens it with can_interface:=slcan can_channel:=<link>); socketcand: a socketcand
server on 127.0.0.1:`port` (can_interface:=socketcand can_channel:=can0, with
host 127.0.0.1 and the port); bus: the gateway on the python-can bus named by
can_interface and can_channel (e.g. socketcan can0 with a real adapter).
transport serial: one pseudo-terminal per segment, `<link>-segment<N>`.

Publishes the truth for tests and operators: emulator/joint_states,
emulator/tendon_forces, emulator/actuator_states (same names and units as hand_sim) and
/diagnostics (torque mode and temperature per servo). Faults on request on emulator/fault
(std_msgs/String): "drop 0.2", "corrupt 0.2", "mute <servo>", "unmute <servo>",
"overheat <servo> [degC]", "gateway off|on", "late <seconds>" (every gateway answer that
late), "unplug <seconds>", "echo on|off", "noise on|off", "clear".
"""

from __future__ import annotations

import threading
from typing import Any

import can
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from hand_description import load_hand
from hand_runtime import ParameterSpec, build_or_destroy, declare_parameters, run_node
from hand_runtime.fixed_layout_encoders import JointStateEncoder
from hand_servo_bridge.servo_map import load_servo_map
from hand_servo_emulator.emulator import HandEmulator

DEFAULT_LINK = "/tmp/hand_servo_emulator/can0"


class EmulatorNode(Node):
    PARAMETERS = [
        ParameterSpec("preset", "pupin", "hand preset (hand_description) or YAML file"),
        ParameterSpec("servo_map", "", "servo map YAML (default: hand_servo_bridge's "
                      "config/servo_map.yaml): the emulated hardware's wiring"),
        ParameterSpec("transport", "can", "can (gateway) or serial (RS-485 lines)"),
        ParameterSpec("link", DEFAULT_LINK, "path of the pseudo-terminal to create "
                      "(serial: <link>-segment<N>)"),
        ParameterSpec("serve", "slcan", "transport can: slcan (a pty at link), "
                      "socketcand (TCP on 127.0.0.1:port) or bus (can_interface)"),
        ParameterSpec("port", 29536, "socketcand TCP port on 127.0.0.1 (0: any free)"),
        ParameterSpec("can_interface", "", "serve bus: the python-can interface of the "
                      "gateway (e.g. socketcan); never udp_multicast"),
        ParameterSpec("can_channel", "", "python-can channel for can_interface"),
        ParameterSpec("can_fd", False, "CAN-FD: 64-byte frames"),
        ParameterSpec("thermal_time_constant", 60.0, "s, servo winding temperature"),
        ParameterSpec("seed", 0, "random seed of the faults"),
        ParameterSpec("publish_rate", 50.0, "truth topics per second, Hz"),
        ParameterSpec("diagnostics_period", 0.2, "s between /diagnostics messages"),
    ]

    def __init__(self, **kwargs: Any) -> None:
        kwargs.setdefault("namespace", "/hand")
        super().__init__("hand_servo_emulator", **kwargs)
        build_or_destroy(self, self._build)

    def _build(self) -> None:
        self.p = declare_parameters(self, self.PARAMETERS)
        if not self.p["publish_rate"] > 0:
            raise ValueError("parameter publish_rate must be > 0 Hz")
        self.hand = load_hand(self.p["preset"])
        self.map = load_servo_map(self.p["servo_map"] or None)
        self.emulator = HandEmulator(self.hand, self.map,
                                     thermal_time_constant=self.p["thermal_time_constant"],
                                     seed=int(self.p["seed"]))
        self.emulator.start()
        self.ports: list[Any] = []
        self.gateway = None
        self.lines: list[Any] = []
        self._start_transport()
        hand = self.hand
        self.pubs = {
            "joints": (self.create_publisher(JointState, "emulator/joint_states", 10),
                       JointStateEncoder(hand.joint_names)),
            "tendons": (self.create_publisher(JointState, "emulator/tendon_forces", 10),
                        JointStateEncoder(hand.tendon_names)),
            "servos": (self.create_publisher(JointState, "emulator/actuator_states", 10),
                       JointStateEncoder(hand.servo_names)),
        }
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_subscription(String, "emulator/fault", self._on_fault, 10)
        self.create_timer(1.0 / self.p["publish_rate"], self._publish_truth)
        self.create_timer(self.p["diagnostics_period"], self._diagnose)
        self.get_logger().info(f"emulating {len(self.map.servos)} servos on "
                               f"{len(self.map.segments)} segments at {self.map.baud} baud: "
                               f"{self.where}")

    def _start_transport(self) -> None:
        from hand_servo_emulator.pty_port import PtyPort, SlcanDeviceBus

        link = self.p["link"]
        if self.p["transport"] == "serial":
            from hand_servo_emulator.serial_emulator import SerialLineEmulator

            self.lines = [SerialLineEmulator(self.emulator, s, f"{link}-segment{s}").start()
                          for s in self.map.segments]
            self.ports = [line.port for line in self.lines]
            self.where = ", ".join(str(port.path) for port in self.ports)
            return
        if self.p["transport"] != "can":
            raise ValueError(f"transport must be can or serial, got {self.p['transport']!r}")
        from hand_servo_emulator.gateway_emulator import GatewayEmulator

        serve = self.p["serve"]
        if serve == "bus":
            interface, channel, fd = (self.p["can_interface"], self.p["can_channel"],
                                      self.p["can_fd"])
            if interface == "udp_multicast":
                raise ValueError("udp_multicast is not allowed: it leaves loopback")

            def open_bus() -> can.BusABC:
                return can.Bus(interface=interface, channel=channel, fd=fd)

            self.where = f"python-can {interface}:{channel}"
        elif serve == "socketcand":
            from hand_servo_emulator.socketcand_server import SocketcandServer

            if self.p["can_fd"]:
                raise ValueError("socketcand carries classic CAN only: can_fd must be false")
            server = SocketcandServer(int(self.p["port"]))
            self.ports = [server]
            open_bus = server.bus
            self.where = f"socketcand on 127.0.0.1:{server.port}"
        elif serve == "slcan":
            port = PtyPort(link)
            self.ports = [port]

            def open_bus() -> can.BusABC:
                if not port.plugged:
                    raise OSError("unplugged")
                return SlcanDeviceBus(port)

            self.where = f"slcan on {link}"
        else:
            raise ValueError(f"serve must be slcan, socketcand or bus, got {serve!r}")
        self.gateway = GatewayEmulator(self.emulator, open_bus, fd=self.p["can_fd"]).start()

    # -- faults ---------------------------------------------------------------------------
    def _on_fault(self, msg: String) -> None:
        words = str(msg.data).split()
        faults = self.emulator.faults
        try:
            verb, args = words[0], words[1:]
            if verb in ("drop", "corrupt"):
                setattr(faults, f"{verb}_rate", min(max(float(args[0]), 0.0), 1.0))
            elif verb in ("mute", "unmute"):
                self.emulator.servo(args[0])
                (faults.mute.add if verb == "mute" else faults.mute.discard)(args[0])
            elif verb == "overheat":
                self.emulator.overheat(args[0], float(args[1]) if len(args) > 1 else 80.0)
            elif verb == "gateway":
                faults.gateway_down = args[0] == "off"
            elif verb == "late":
                faults.answer_delay = min(max(float(args[0]), 0.0), 10.0)
            elif verb in ("echo", "noise"):
                setattr(faults, verb, args[0] == "on")
            elif verb == "unplug":
                self._unplug(float(args[0]) if args else 1.0)
            elif verb == "clear":
                faults.clear()
            else:
                raise ValueError(verb)
        except (IndexError, ValueError, KeyError) as exc:
            self.get_logger().warning(f"emulator/fault: cannot do {msg.data!r} ({exc}); see "
                                      "--help for the fault commands")
            return
        self.get_logger().warning(f"fault: {msg.data}")

    def _unplug(self, seconds: float) -> None:
        from hand_servo_emulator.socketcand_server import SocketcandServer

        for port in self.ports:
            if isinstance(port, SocketcandServer):
                port.unplug(seconds)
                return
            port.unplug()

        def replug() -> None:
            for port in self.ports:
                port.plug()
            self.get_logger().info("adapter plugged in again")

        # A daemon timer that destroy_node cancels: a stop during an unplug ends the
        # process now and leaves no link behind (a pending replug would relink after close).
        timer = threading.Timer(seconds, replug)
        timer.daemon = True
        self._replugs = [t for t in getattr(self, "_replugs", []) if t.is_alive()] + [timer]
        timer.start()

    # -- outputs --------------------------------------------------------------------------
    def _publish_truth(self) -> None:
        emu = self.emulator
        with emu.lock:
            sim = emu.sim
            tensions = sim.tendon_tensions()
            readouts = {
                "joints": (sim.joint_positions(), sim.joint_velocities(), sim.joint_efforts()),
                "tendons": (sim.tendon_excursions(), sim.tendon_rates(), tensions),
                "servos": (sim.actuator_positions(), sim.actuator_velocities(),
                           sim.data.actuator_force[sim.actuator_ids].copy()),
            }
        sec, nanosec = divmod(self.get_clock().now().nanoseconds, 1_000_000_000)
        for key, (pub, encoder) in self.pubs.items():
            pub.publish(encoder.encode(sec, nanosec, *readouts[key]))

    def _diagnose(self) -> None:
        modes = self.emulator.torque_modes()
        temps = self.emulator.truth()["temperatures"]
        faults = self.emulator.faults
        # The emulated hardware itself is always fine: OK (a bytes field, as generated).
        statuses = [
            DiagnosticStatus(level=DiagnosticStatus.OK, name=f"{self.get_name()}: {name}",
                             message=modes[name].name.lower(), hardware_id="emulator",
                             values=[KeyValue(key="torque", value=modes[name].name.lower()),
                                     KeyValue(key="temperature_degC", value=f"{t:.1f}"),
                                     KeyValue(key="muted",
                                              value=str(name in faults.mute).lower())])
            for name, t in zip(self.emulator.map.names, temps)]
        array = DiagnosticArray(status=statuses)
        array.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(array)

    def destroy_node(self) -> Any:
        # Also called after a failed __init__ (bad parameters): only what exists.
        for timer in getattr(self, "_replugs", []):
            timer.cancel()
        if getattr(self, "gateway", None) is not None:
            self.gateway.stop()
        for line in getattr(self, "lines", []):
            line.stop()
        for port in getattr(self, "ports", []):
            port.close()
        if hasattr(self, "emulator"):
            self.emulator.stop()
        return super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    return run_node(EmulatorNode, executable="emulator_node", description=__doc__, argv=argv)


if __name__ == "__main__":
    raise SystemExit(main())
