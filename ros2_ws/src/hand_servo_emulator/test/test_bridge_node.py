"""The bridge node in this process on rclpy, against the emulated hardware on python-can's
virtual bus: what the shell adds to the core, seen where a user sees it (the bytes of
/diagnostics, /rosout, the state topics, the servos' torque)."""

import os
import re
import sys
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import Log
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from hand_description import load_hand
from hand_runtime.testing import wait_for
from hand_servo_bridge import protocol as p
from hand_servo_bridge.bridge_node import BridgeNode

N = len(load_hand("pupin").servo_names)
BRIDGE = "hand_servo_bridge: "


class Shell:
    """The bridge node and the test's probe, spun by one executor in the test's thread (the
    bridge's bus thread publishes and never spins), with what the probe heard."""

    def __init__(self, probe, hardware):
        self.hardware = hardware
        self.node = BridgeNode(parameter_overrides=[
            Parameter("can_interface", value="virtual"),
            Parameter("can_channel", value=hardware.channel),
            Parameter("diagnostics_period", value=0.2)])
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(probe)
        self.executor.add_node(self.node)
        self.logs = []         # (severity, text) the bridge logged, from /rosout
        self.joint_states = 0  # joint_states messages received
        self.diagnostics = []  # (raw CDR bytes, rclpy's decoding) of the bridge's /diagnostics
        probe.create_subscription(Log, "/rosout", self._on_log, QoSProfile(
            depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        probe.create_subscription(JointState, "/hand/joint_states", self._on_joint_states, 10)
        probe.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 50,
                                  raw=True)
        self.commands = probe.create_publisher(JointState, "/hand/actuator_commands", 10)

    def _on_log(self, msg):
        if msg.name == self.node.get_logger().name:
            self.logs.append((msg.level, msg.msg))

    def _on_joint_states(self, msg):
        self.joint_states += 1

    def _on_diagnostics(self, raw):
        msg = deserialize_message(raw, DiagnosticArray)
        if msg.status and msg.status[0].name.startswith(BRIDGE):
            self.diagnostics.append((raw, msg))

    def spin_until(self, predicate, timeout=30.0):
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.05)
        return True

    def logged(self, severity, text):
        return [m for level, m in self.logs if level == severity and text in m]

    def torque(self):
        return set(self.hardware.emulator.torque_modes().values())

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture
def shell(rt_node, virtual_hardware):
    made = Shell(rt_node, virtual_hardware)
    yield made
    made.close()


# -- a second reader of the wire bytes ----------------------------------------------------
_PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
               "uint16", "int32", "uint32", "int64", "uint64", "string", "wstring"}


def _msg_file(type_name):
    package, _, name = type_name.split("/")
    prefixes = [*filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)),
                sys.prefix]  # a sourced ROS 2, or the wheels' share/ in this venv
    for prefix in prefixes:
        path = Path(prefix, "share", package, "msg", f"{name}.msg")
        if path.is_file():
            return path
    raise FileNotFoundError(f"{name}.msg of {package} under {prefixes}")


def ros2msg_schema(type_name):
    """The type's ros2msg schema as rosbag2 writes it into MCAP (its definition, then each
    type it uses after a `MSG:` line), from the installed .msg files."""
    texts, todo = {}, [type_name]
    while todo:
        name = todo.pop(0)
        if name in texts:
            continue
        texts[name] = _msg_file(name).read_text()
        for line in texts[name].splitlines():
            line = line.split("#", 1)[0].strip()
            field_type = re.split(r"[\[<]", line.split()[0])[0] if line else "bool"
            if field_type not in _PRIMITIVES:
                package, _, used = field_type.rpartition("/")
                todo.append(f"{package or name.split('/')[0]}/msg/{used}")
    main, *used = texts.items()
    return main[1] + "".join(f"\n{'=' * 80}\nMSG: {n.replace('/msg/', '/')}\n{text}"
                             for n, text in used)


def second_readers(type_name):
    """Decoders of raw CDR that share no code with rclpy: mcap_ros2's (the bag library's
    reader), and rosbags' where it is installed."""
    from mcap_ros2._dynamic import generate_dynamic

    readers = {"mcap_ros2": generate_dynamic(type_name, ros2msg_schema(type_name))[type_name]}
    try:
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        return readers
    store = get_typestore(Stores.ROS2_JAZZY)
    readers["rosbags"] = lambda raw: store.deserialize_cdr(raw, type_name)
    return readers


def test_diagnostics_levels_decode_the_same_in_rclpy_and_a_second_reader(shell):
    """/diagnostics bytes decode to levels OK, then ERROR (gateway silent), in rclpy and mcap_ros2."""
    # rosbags too where it is installed.
    def newest_with(levels):
        """The newest message whose bridge levels (bus first) are `levels`, if any."""
        for raw, msg in reversed(shell.diagnostics):
            if [s.level for s in msg.status] == levels:
                return raw
        return None

    ok = [DiagnosticStatus.OK] * (N + 1)
    assert shell.spin_until(lambda: newest_with(ok) is not None), \
        [[s.level for s in m.status] for _, m in shell.diagnostics[-3:]]
    shell.hardware.emulator.faults.gateway_down = True  # silent: every link lost
    error = [DiagnosticStatus.OK] + [DiagnosticStatus.ERROR] * N  # the bus itself is open
    assert shell.spin_until(lambda: newest_with(error) is not None), \
        [[s.level for s in m.status] for _, m in shell.diagnostics[-3:]]
    readers = second_readers("diagnostic_msgs/msg/DiagnosticArray")
    for levels, expected in ((ok, 0), (error, 2)):
        raw = newest_with(levels)
        mine = deserialize_message(raw, DiagnosticArray)
        for name, read in readers.items():
            theirs = read(raw)
            assert [s.name for s in theirs.status] == [s.name for s in mine.status], name
            assert [s.level for s in theirs.status] == [s.level[0] for s in mine.status], name
            assert {s.level for s in theirs.status[1:]} == {expected}, name
            assert [(v.key, v.value) for v in theirs.status[0].values] == \
                [(v.key, v.value) for v in mine.status[0].values], name


def test_the_bus_thread_logs_a_lost_link_and_its_recovery_and_cycles_on(shell):
    """A WARN and an INFO from the bus thread reach /rosout, and joint states keep coming."""
    assert shell.spin_until(lambda: shell.joint_states > 0)
    shell.hardware.emulator.faults.gateway_down = True
    assert shell.spin_until(lambda: shell.logged(Log.WARN, "link lost")), shell.logs
    shell.hardware.emulator.faults.gateway_down = False
    assert shell.spin_until(lambda: shell.logged(Log.INFO, "the gateway answers again")), \
        shell.logs
    seen = shell.joint_states
    assert shell.spin_until(lambda: shell.joint_states > seen + 10), shell.logs
    assert shell.node.failure == "" and shell.node._thread.is_alive()


def test_a_failing_bus_thread_is_reported_and_stops_the_servos(shell):
    """A bus thread exception: logged, servos torque off, ERROR on /diagnostics, commands refused."""
    # The log has the traceback; the report repeats (bus ERROR, servos STALE).
    assert shell.spin_until(lambda: shell.torque() == {p.TorqueMode.ON} and
                            shell.joint_states > 0)
    core = shell.node.core
    real_cycle = core.cycle

    def fail_once(now=None):
        core.cycle = real_cycle  # the stop that follows runs the real cycle
        raise RuntimeError("injected fault")

    core.cycle = fail_once
    assert shell.spin_until(lambda: shell.logged(Log.ERROR, "RuntimeError: injected fault")), \
        shell.logs
    assert "Traceback" in shell.logged(Log.ERROR, "RuntimeError: injected fault")[0]
    assert shell.spin_until(lambda: shell.torque() == {p.TorqueMode.OFF}), shell.torque()
    assert wait_for(lambda: not shell.node._thread.is_alive(), 10)

    def failure_reports():
        return [m for _, m in shell.diagnostics if m.status[0].level == DiagnosticStatus.ERROR
                and "injected fault" in m.status[0].message]

    assert shell.spin_until(lambda: len(failure_reports()) >= 3), shell.diagnostics[-1:]
    report = failure_reports()[-1]
    assert "servos stopped (torque off)" in report.status[0].message
    assert len(report.status) == N + 1
    assert {s.level for s in report.status[1:]} == {DiagnosticStatus.STALE}
    command = JointState(name=["index_mcp_servo"], position=[0.5])
    assert shell.spin_until(lambda: shell.commands.publish(command) or shell.logged(
        Log.WARN, "bus thread failed")), shell.logs
    assert "ignoring actuator_commands" in shell.logged(Log.WARN, "bus thread failed")[0]
    assert shell.torque() == {p.TorqueMode.OFF}
