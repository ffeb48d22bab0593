"""The simulator's outgoing topics: one preallocated message per topic, refilled per publish."""

from __future__ import annotations

from typing import Any

import numpy as np

import hand_runtime as rt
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


WORLD_FRAME = "world"  # shared by every hand on a domain: never prefixed


class StateMessages:
    def __init__(self, node: Any, hand: HandModel, sim_frames: list[tuple[str, str]],
                 frame_prefix: str = "") -> None:
        def frame(name: str) -> str:  # as robot_state_publisher's frame_prefix does
            return name if name == WORLD_FRAME else f"{frame_prefix}{name}"

        js = rt.msg_type("sensor_msgs/msg/JointState")
        wrench = rt.msg_type("geometry_msgs/msg/WrenchStamped")
        self._js = {
            "joints": (node.create_publisher(js, "joint_states", 10),
                       JointStateEncoder(hand.joint_names)),
            "tendons": (node.create_publisher(js, "tendon_forces", 10),
                        JointStateEncoder(hand.tendon_names)),
            "servos": (node.create_publisher(js, "actuator_states", 10),
                       JointStateEncoder(hand.servo_names)),
        }
        self._wrenches = [
            (node.create_publisher(wrench, f"{finger}/tip_wrench", 10),
             WrenchStampedEncoder(frame(tip)))
            for finger, tip in zip(hand.finger_names, hand.tip_site_names)]
        self._clock_pub = node.create_publisher(rt.msg_type("rosgraph_msgs/msg/Clock"),
                                                "/clock", 10)
        self.clock_enabled = True
        self._tf = TFMessageEncoder([(frame(p), frame(c)) for p, c in sim_frames])
        self._tf_pub = node.create_publisher(rt.msg_type("tf2_msgs/msg/TFMessage"), "/tf", 10)
        self._diag_pub = node.create_publisher(
            rt.msg_type("diagnostic_msgs/msg/DiagnosticArray"), "/diagnostics", 10)
        self._node = node
        self._fingers = list(hand.finger_names)

    def publish_clock(self, sim_time: float) -> None:
        if self.clock_enabled:
            self._clock_pub.publish(encode_clock(*_split(sim_time)))

    def publish_state(self, sim: HandSimulation) -> None:
        tensions = sim.tendon_tensions()
        readouts = {
            "joints": (sim.joint_positions(), sim.joint_velocities(), sim.joint_efforts(tensions)),
            "tendons": (sim.tendon_excursions(), sim.tendon_rates(), tensions),
            "servos": (sim.actuator_positions(), sim.actuator_velocities(),
                       sim.actuator_efforts()),
        }
        sec, nanosec = _split(sim.time)
        for key, (pub, encoder) in self._js.items():
            pub.publish(encoder.encode(sec, nanosec, *readouts[key]))
        for (pub, encoder), wrench in zip(self._wrenches, sim.tip_wrenches()):
            pub.publish(encoder.encode(sec, nanosec, wrench.tolist()))

    def publish_tf(self, sim: HandSimulation) -> None:
        self._tf_pub.publish(self._tf.encode(*_split(sim.time), sim.tf_poses()))

    def publish_diagnostics(self, sim: HandSimulation, achieved: float, wanted: float,
                            paused: bool, behind: bool, lag: float = 0.0,
                            dropped: float = 0.0, clock_note: str = "") -> None:
        status_cls = rt.msg_type("diagnostic_msgs/msg/DiagnosticStatus")
        kv = rt.msg_type("diagnostic_msgs/msg/KeyValue")
        level = status_cls.WARN if behind or sim.estopped else status_cls.OK
        message = ("estop active" if sim.estopped else "paused" if paused else
                   "cannot keep up with real time" if behind else "running")
        # the namespace in both, so two hands on one domain stay apart on /diagnostics
        node = self._node
        status = status_cls(level=level,
                            name=f"{node.get_fully_qualified_name()}: physics",
                            message=message, hardware_id=f"mujoco{node.get_namespace()}")
        self_contact = np.linalg.norm(sim.tip_self_wrenches()[:, :3], axis=1)
        status.values = [kv(key=k, value=v) for k, v in (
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
        array = rt.msg_type("diagnostic_msgs/msg/DiagnosticArray")(status=[status])
        # sim time, like every other topic of the simulator (it is the clock's source)
        _stamp(array.header.stamp, sim.time)
        self._diag_pub.publish(array)
