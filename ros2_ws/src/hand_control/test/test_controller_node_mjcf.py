"""controller_node on MJCF hands that are none of ours, over real rclpy: it drives the
model's own actuators (by their names, from the first joint state on), and a hand it
cannot drive is refused at start with a sentence saying why (exit code 2)."""

import sys
from pathlib import Path

import numpy as np
from sensor_msgs.msg import JointState as JS

from hand_description import HandModel
from hand_runtime.testing import NodeProcess, spin_until

HANDS = Path(__file__).resolve().parents[2] / "hand_description" / "test" / "mjcf_hands"


def controller(mjcf: Path) -> NodeProcess:
    return NodeProcess([sys.executable, "-m", "hand_control.controller_node", "--ros-args",
                        "-p", f"mjcf:={mjcf}"])


def test_it_commands_the_actuators_of_a_hand_with_fewer_actuators_than_tendons(rt_node):
    """The gripper: 4 tendons, 3 actuators (two tendon motors, a wrist servo)."""
    path = HANDS / "gripper2.xml"
    hand = HandModel.from_mjcf(path)
    commands = []
    rt_node.create_subscription(JS, "/hand/actuator_commands", commands.append, 50)
    states = rt_node.create_publisher(JS, "/hand/joint_states", 10)
    posture = [0.0, 0.3, 0.2, 0.3, 0.2]
    rt_node.create_timer(0.004, lambda: states.publish(
        JS(name=hand.joint_names, position=posture, velocity=[0.0] * hand.n_joints)))
    with controller(path) as proc:
        assert spin_until(rt_node, lambda: len(commands) > 20, 60), proc.output[-3000:]
        assert proc.proc.poll() is None, proc.output[-3000:]
    assert "controlling 'gripper2'" in proc.output
    last = commands[-1]
    assert list(last.name) == hand.servo_names
    cmd = np.array(last.position)
    assert np.all(np.isfinite(cmd))
    flexor_motors = [hand.servo_names.index(n) for n in ("left_flexor_motor",
                                                         "right_flexor_motor")]
    # holding the bent fingers: each flexor motor pulls (ctrl < 0), within its -20..0
    assert np.all(cmd[flexor_motors] < 0) and np.all(cmd[flexor_motors] >= -20)


def test_a_hand_it_cannot_drive_is_refused_at_start(tmp_path):
    xml = (HANDS / "gripper2.xml").read_text()
    servo = '<position name="wrist_servo" joint="wrist" kp="2" kv="0.05" ctrlrange="-1 1"/>'
    assert servo in xml
    path = tmp_path / "velocity_wrist.xml"
    path.write_text(xml.replace(servo, '<velocity name="wrist_servo" joint="wrist" kv="0.1"/>'))
    with controller(path) as proc:
        proc.proc.wait(timeout=60)
    assert proc.proc.returncode == 2, proc.output
    assert "cannot drive actuator 'wrist_servo'" in proc.output
