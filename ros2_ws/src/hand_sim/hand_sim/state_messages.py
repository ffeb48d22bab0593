"""The simulator's outgoing topics. The hot ones (joint, tendon and servo states, tip
wrenches, /clock, /tf: over 2,000 messages per second of sim time) are pre-serialized
by the fixed-layout encoders and published as bytes; /diagnostics, once a second, is a
generated message."""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage

from hand_description import HandModel
from hand_runtime.fixed_layout_encoders import (
    JointStateEncoder, TFMessageEncoder, WrenchStampedEncoder, encode_clock,
)
from hand_sim.simulation import HandSimulation


def _split(seconds: float) -> tuple[int, int]:
    """Sim time as (sec, nanosec) for a builtin_interfaces/Time."""
    return divmod(int(round(seconds * 1e9)), 1_000_000_000)


def _stamp(msg_time: Any, seconds: float) -> None:
    msg_time.sec, msg_time.nanosec = _split(seconds)


STATE_DEPTH = 100  # writer history of the state topics, messages
WORLD_FRAME = "world"  # shared by every hand on a domain: never prefixed


def _sender(publisher: Any) -> Callable[[bytes], None]:
    """Publishes serialized bytes on `publisher`. rclpy's Publisher.publish spends about
    half of a small message's cost (1.1 of 2.4 us, measured) on a type dispatch and a
    guard against destruction from another thread; its handle's publish_raw is the same
    call without them. Safe here: the sim publishes and is destroyed on the executor's
    one thread. Falls back to publish where a handle has no publish_raw."""
    return getattr(publisher.handle, "publish_raw", None) or publisher.publish


class StateMessages:
    def __init__(self, node: Any, hand: HandModel, sim_frames: list[tuple[str, str]],
                 frame_prefix: str = "") -> None:
        def frame(name: str) -> str:  # as robot_state_publisher's frame_prefix does
            return name if name == WORLD_FRAME else f"{frame_prefix}{name}"

        # Reliable, keep last STATE_DEPTH: a reliable reader that stalls (a recorder on a
        # loaded machine) loses samples once they fall out of the writer's history; 10
        # (ROS's usual depth) is 40 ms at 250 Hz, STATE_DEPTH 0.4 s. Any depth matches.
        self.publishers = {
            "joints": node.create_publisher(JointState, "joint_states", STATE_DEPTH),
            "tendons": node.create_publisher(JointState, "tendon_forces", STATE_DEPTH),
            "servos": node.create_publisher(JointState, "actuator_states", STATE_DEPTH),
            **{f"{finger}/tip_wrench": node.create_publisher(
                WrenchStamped, f"{finger}/tip_wrench", STATE_DEPTH)
               for finger in hand.finger_names},
            "/clock": node.create_publisher(Clock, "/clock", STATE_DEPTH),
            "/tf": node.create_publisher(TFMessage, "/tf", STATE_DEPTH),
        }
        send = {key: _sender(pub) for key, pub in self.publishers.items()}
        self._js = [(send["joints"], JointStateEncoder(hand.joint_names)),
                    (send["tendons"], JointStateEncoder(hand.tendon_names)),
                    (send["servos"], JointStateEncoder(hand.servo_names))]
        self._wrenches = [(send[f"{finger}/tip_wrench"], WrenchStampedEncoder(frame(tip)))
                          for finger, tip in zip(hand.finger_names, hand.tip_site_names)]
        self._send_clock = send["/clock"]
        self.clock_enabled = True
        self._tf = TFMessageEncoder([(frame(p), frame(c)) for p, c in sim_frames])
        self._send_tf = send["/tf"]
        self._diag_pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._node = node
        self._fingers = list(hand.finger_names)

    def publish_clock(self, sim_time: float) -> None:
        if self.clock_enabled:
            self._send_clock(encode_clock(*_split(sim_time)))

    def publish_state(self, sim: HandSimulation) -> None:
        """joint_states, tendon_forces, actuator_states and the tip wrenches of this step."""
        tensions = sim.tendon_tensions()
        readouts = (
            (sim.joint_positions(), sim.joint_velocities(), sim.joint_efforts()),
            (sim.tendon_excursions(), sim.tendon_rates(), tensions),
            (sim.actuator_positions(), sim.actuator_velocities(), sim.actuator_efforts()),
        )
        sec, nanosec = _split(sim.time)
        for (send, encoder), values in zip(self._js, readouts):
            send(encoder.encode(sec, nanosec, *values))
        for (send, encoder), wrench in zip(self._wrenches, sim.tip_wrenches().tolist()):
            send(encoder.encode(sec, nanosec, wrench))

    def publish_tf(self, sim: HandSimulation) -> None:
        self._send_tf(self._tf.encode(*_split(sim.time), sim.tf_poses()))

    def publish_diagnostics(self, sim: HandSimulation, achieved: float, wanted: float,
                            paused: bool, behind: bool, lag: float = 0.0,
                            dropped: float = 0.0, clock_note: str = "") -> None:
        level = DiagnosticStatus.WARN if behind or sim.estopped else DiagnosticStatus.OK
        message = ("estop active" if sim.estopped else "paused" if paused else
                   "cannot keep up with real time" if behind else "running")
        # the namespace in both, so two hands on one domain stay apart on /diagnostics
        node = self._node
        status = DiagnosticStatus(level=level,
                                  name=f"{node.get_fully_qualified_name()}: physics",
                                  message=message, hardware_id=f"mujoco{node.get_namespace()}")
        self_contact = np.linalg.norm(sim.tip_self_wrenches()[:, :3], axis=1)
        status.values = [KeyValue(key=k, value=v) for k, v in (
            ("real_time_factor", f"{achieved:.3f}"), ("real_time_factor_goal", f"{wanted:g}"),
            ("sim_time", f"{sim.time:.3f}"),
            # behind wall time now (caught up in bounded bursts) and given up at stalls
            ("lag_s", f"{lag:.4f}"), ("dropped_lag_s", f"{dropped:.3f}"),
            ("estop", str(sim.estopped).lower()),
            ("paused", str(paused).lower()),
            ("publishes_clock", str(self.clock_enabled).lower()),
            *([("clock", clock_note)] if clock_note else []),
            ("max_tendon_tension_N", f"{float(np.max(sim.tendon_tensions(), initial=0)):.2f}"),
            # the hand touching itself (not in tip_wrench, which is contact with the world)
            *[(f"{finger}_tip_self_contact_N", f"{force:.2f}")
              for finger, force in zip(self._fingers, self_contact)],
        )]
        array = DiagnosticArray(status=[status])
        # sim time, like every other topic of the simulator (it is the clock's source)
        _stamp(array.header.stamp, sim.time)
        self._diag_pub.publish(array)
