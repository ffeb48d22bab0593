"""The simulator's outgoing topics: one preallocated message per topic, refilled per publish."""

from __future__ import annotations

from typing import Any

import numpy as np

import hand_runtime as rt
from hand_description import HandModel
from hand_sim.simulation import HandSimulation


def _stamp(msg_time: Any, seconds: float) -> None:
    ns = int(round(seconds * 1e9))
    msg_time.sec, msg_time.nanosec = divmod(ns, 1_000_000_000)


class StateMessages:
    def __init__(self, node: Any, hand: HandModel) -> None:
        js = rt.msg_type("sensor_msgs/msg/JointState")
        wrench = rt.msg_type("geometry_msgs/msg/WrenchStamped")
        self._js = {
            "joints": (node.create_publisher(js, "/hand/joint_states", 10),
                       js(name=list(hand.joint_names))),
            "tendons": (node.create_publisher(js, "/hand/tendon_forces", 10),
                        js(name=list(hand.tendon_names))),
            "servos": (node.create_publisher(js, "/hand/actuator_states", 10),
                       js(name=list(hand.servo_names))),
        }
        self._wrenches = []
        for finger, tip in zip(hand.finger_names, hand.tip_site_names):
            msg = wrench()
            msg.header.frame_id = tip
            self._wrenches.append(
                (node.create_publisher(wrench, f"/hand/{finger}/tip_wrench", 10), msg))
        self._clock_pub = node.create_publisher(rt.msg_type("rosgraph_msgs/msg/Clock"),
                                                "/clock", 10)
        self._clock = rt.msg_type("rosgraph_msgs/msg/Clock")()
        self._tf_pub = node.create_publisher(rt.msg_type("tf2_msgs/msg/TFMessage"), "/tf", 10)
        self._diag_pub = node.create_publisher(
            rt.msg_type("diagnostic_msgs/msg/DiagnosticArray"), "/diagnostics", 10)
        self._node = node

    def publish_clock(self, sim_time: float) -> None:
        _stamp(self._clock.clock, sim_time)
        self._clock_pub.publish(self._clock)

    def publish_state(self, sim: HandSimulation) -> None:
        readouts = {
            "joints": (sim.joint_positions(), sim.joint_velocities(), sim.joint_efforts()),
            "tendons": (sim.tendon_excursions(), sim.tendon_rates(), sim.tendon_tensions()),
            "servos": (sim.actuator_positions(), sim.actuator_velocities(),
                       sim.actuator_efforts()),
        }
        for key, (pub, msg) in self._js.items():
            _stamp(msg.header.stamp, sim.time)
            msg.position, msg.velocity, msg.effort = readouts[key]
            pub.publish(msg)
        for (pub, msg), w in zip(self._wrenches, sim.tip_wrenches()):
            _stamp(msg.header.stamp, sim.time)
            f, t = msg.wrench.force, msg.wrench.torque
            f.x, f.y, f.z, t.x, t.y, t.z = (float(v) for v in w)
            pub.publish(msg)

    def publish_tf(self, sim: HandSimulation) -> None:
        ts = rt.msg_type("geometry_msgs/msg/TransformStamped")
        msg = rt.msg_type("tf2_msgs/msg/TFMessage")()
        for tf in sim.transforms():
            item = ts()
            _stamp(item.header.stamp, sim.time)
            item.header.frame_id, item.child_frame_id = tf.parent, tf.child
            tr, rot = item.transform.translation, item.transform.rotation
            tr.x, tr.y, tr.z = (float(v) for v in tf.translation)
            rot.w, rot.x, rot.y, rot.z = (float(v) for v in tf.rotation)
            msg.transforms.append(item)
        self._tf_pub.publish(msg)

    def publish_diagnostics(self, sim: HandSimulation, achieved: float, wanted: float,
                            paused: bool, behind: bool) -> None:
        status_cls = rt.msg_type("diagnostic_msgs/msg/DiagnosticStatus")
        kv = rt.msg_type("diagnostic_msgs/msg/KeyValue")
        level = status_cls.WARN if behind or sim.estopped else status_cls.OK
        message = ("estop active" if sim.estopped else "paused" if paused else
                   "cannot keep up with real time" if behind else "running")
        status = status_cls(level=level,
                            name=f"{self._node.get_name()}: physics", message=message,
                            hardware_id="mujoco")
        status.values = [kv(key=k, value=v) for k, v in (
            ("real_time_factor", f"{achieved:.3f}"), ("real_time_factor_goal", f"{wanted:g}"),
            ("sim_time", f"{sim.time:.3f}"), ("estop", str(sim.estopped).lower()),
            ("paused", str(paused).lower()),
            ("max_tendon_tension_N", f"{float(np.max(sim.tendon_tensions(), initial=0)):.2f}"),
        )]
        array = rt.msg_type("diagnostic_msgs/msg/DiagnosticArray")(status=[status])
        array.header.stamp = self._node.get_clock().now().to_msg()
        self._diag_pub.publish(array)
