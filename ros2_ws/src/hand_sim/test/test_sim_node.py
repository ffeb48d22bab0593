"""sim_node in its own process, driven and observed over real DDS on loopback."""

import os
import signal
import time

import numpy as np
import pytest

import hand_runtime as rt
from hand_description import load_hand
from hand_runtime.parameters import to_value_msg
from hand_runtime.testing import spin_until

HAND = load_hand("pupin")
JS = rt.msg_type("sensor_msgs/msg/JointState")


@pytest.fixture(scope="module")
def sim(start_sim):
    with start_sim("scene:=empty") as proc:
        yield proc
    assert proc.proc.returncode == 0, proc.output[-3000:]


@pytest.fixture
def probe(sim, rt_node, make_probe):
    probe = make_probe(rt_node)
    assert spin_until(rt_node, lambda: "/hand/joint_states" in probe.latest, 30), sim.output
    assert probe.reset.wait_for_service(10)
    assert probe.reset.call(rt.srv_type("std_srvs/srv/Trigger").Request(), 10).success
    probe.wait(0.3)  # drain what was in flight before the reset
    probe.history.clear()
    return probe


def test_names_and_rates(probe):
    probe.wait(1.0)
    states = probe.history["/hand/joint_states"]
    assert list(states[-1].name) == HAND.joint_names
    assert list(probe.latest["/hand/tendon_forces"].name) == HAND.tendon_names
    assert list(probe.latest["/hand/actuator_states"].name) == HAND.servo_names
    assert 150 < len(states) < 300  # 250 Hz publishing at real time
    stamps = [s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in states]
    np.testing.assert_allclose(np.diff(stamps), 0.004, atol=1e-6)  # sim-time stamps


def test_drum_targets_flex_the_index_finger(probe):
    before = probe.joints()["index_mcp"]
    probe.command(["index_mcp_servo", "index_pip_servo"], [2.0, 1.5])
    probe.wait(1.5)
    assert probe.joints()["index_mcp"] > before + 0.5
    assert probe.joints()["index_pip"] > 0.1


def test_tensions_are_k_times_stretch_and_zero_when_slack(probe):
    probe.command(["index_mcp_servo"], [1.5])
    probe.wait(1.5)
    servos = {s.header.stamp.nanosec + 10**9 * s.header.stamp.sec: s
              for s in probe.history["/hand/actuator_states"][-50:]}
    tendon = probe.history["/hand/tendon_forces"][-1]
    stamp = tendon.header.stamp.nanosec + 10**9 * tendon.header.stamp.sec
    theta = np.asarray(servos[stamp].position[: HAND.n_tendons])  # same sim step
    stretch = HAND.drum_radius * theta - np.asarray(tendon.position)
    tension = np.asarray(tendon.effort)
    assert np.all(tension >= 0)
    taut = stretch > 1e-4
    assert taut[HAND.tendon_names.index("index_mcp_tendon")]
    np.testing.assert_allclose(tension[taut], HAND.spring_stiffness * stretch[taut], rtol=0.01)
    assert np.all(tension[stretch < 0] == 0)


def test_estop_relaxes_the_hand(probe):
    probe.command(HAND.servo_names[:20], [2.0] * 20)
    probe.wait(1.5)
    flexed = sum(probe.joints()[n] for n in HAND.joint_names[:20])
    probe.estop.publish(rt.msg_type("std_msgs/msg/Bool")(data=True))
    probe.wait(3.0)
    relaxed = sum(probe.joints()[n] for n in HAND.joint_names[:20])
    servos = probe.latest["/hand/actuator_states"]
    probe.estop.publish(rt.msg_type("std_msgs/msg/Bool")(data=False))
    probe.wait(0.3)
    assert relaxed < 0.3 * flexed
    assert np.all(np.asarray(servos.effort) == 0)  # limp


def test_reset_restores_the_initial_posture(probe):
    initial = probe.joints()
    probe.command(HAND.servo_names[:20], [2.5] * 20)
    probe.wait(1.0)
    assert probe.joints()["middle_mcp"] > initial["middle_mcp"] + 0.3
    reply = probe.reset.call(rt.srv_type("std_srvs/srv/Trigger").Request(), 10)
    assert reply.success
    probe.wait(0.1)
    clock = probe.latest["/clock"].clock
    assert clock.sec == 0 and clock.nanosec < 200_000_000
    now = probe.joints()
    assert max(abs(now[n] - initial[n]) for n in HAND.joint_names) < 0.02


def test_bad_commands_change_nothing(probe, sim):
    probe.wait(0.5)
    before = np.asarray(probe.latest["/hand/actuator_states"].position)
    probe.command(["index_mcp_servo"], [float("nan")])
    probe.command(["no_such_servo"], [1.0])
    probe.command(["index_mcp_servo", "index_pip_servo"], [1.0])  # wrong length
    newer = JS(name=["index_pip_servo"], position=[0.0])
    newer.header.stamp.sec = 100
    older = JS(name=["index_mcp_servo"], position=[3.0])
    older.header.stamp.sec = 99  # out of order: refused
    probe.commands.publish(newer)
    probe.commands.publish(older)
    probe.wait(1.0)
    after = np.asarray(probe.latest["/hand/actuator_states"].position)
    np.testing.assert_allclose(after, before, atol=1e-3)


def test_pause_stops_sim_time(probe):
    request = rt.srv_type("std_srvs/srv/SetBool").Request(data=True)
    assert probe.pause.call(request, 10).message == "paused"
    probe.wait(0.3)
    t0 = probe.latest["/clock"].clock.nanosec
    probe.wait(0.5)
    assert probe.latest["/clock"].clock.nanosec == t0
    assert probe.pause.call(rt.srv_type("std_srvs/srv/SetBool").Request(data=False), 10).success


def test_real_time_factor_changes_at_run_time(probe):
    set_params = probe.node.create_client(rt.srv_type("rcl_interfaces/srv/SetParameters"),
                                          "/hand/hand_sim/set_parameters")
    assert set_params.wait_for_service(10)

    def set_param(name, value):
        msg = rt.msg_type("rcl_interfaces/msg/Parameter")(name=name)
        msg.value = to_value_msg(rt.Parameter(name, value=value))
        request = rt.srv_type("rcl_interfaces/srv/SetParameters").Request(parameters=[msg])
        return set_params.call(request, 10).results[0]

    def sim_seconds_per_second(factor):
        # Between the least-delayed /clock samples of two windows 1 s apart: a probe that
        # was not scheduled for a while hears stale samples late, which a plain "latest
        # message" reading takes for the sim running slow.
        wall0, sim0 = probe.clock_point(0.3, factor)
        probe.wait(0.7)
        wall1, sim1 = probe.clock_point(0.3, factor)
        return (sim1 - sim0) / (wall1 - wall0)

    try:
        assert set_param("real_time_factor", 2.0).successful
        probe.wait(0.2)
        assert 1.6 < sim_seconds_per_second(2.0) < 2.3
    finally:
        assert set_param("real_time_factor", 1.0).successful
    # start-only parameters are read-only, refused with rclpy's own reason
    for name, value in (("scene", "box"), ("physics_rate", 500.0), ("preset", "human22")):
        refused = set_param(name, value)
        assert not refused.successful
        assert refused.reason == f"Trying to set a read-only parameter: {name}."
    describe = probe.node.create_client(rt.srv_type("rcl_interfaces/srv/DescribeParameters"),
                                        "/hand/hand_sim/describe_parameters")
    request = rt.srv_type("rcl_interfaces/srv/DescribeParameters").Request(
        names=["scene", "physics_rate", "preset", "real_time_factor"])
    described = describe.call(request, 10).descriptors
    assert [d.read_only for d in described] == [True, True, True, False]


def test_sim_time_catches_up_after_a_stall(probe, sim):
    # The process is not run for 200 ms (SIGSTOP: a scheduling stall, made long and
    # certain). Sim time must then catch up with wall time, not keep the stall as lag.
    wall0, sim0 = probe.clock_point(0.5)
    os.kill(sim.proc.pid, signal.SIGSTOP)
    time.sleep(0.2)
    os.kill(sim.proc.pid, signal.SIGCONT)
    probe.wait(2.0)  # catching 200 ms up takes ~200 ms at the 2x burst bound, if the
    # machine has the CPU to spare; give a loaded one longer
    wall1, sim1 = probe.clock_point(0.5)
    lag = (wall1 - wall0) - (sim1 - sim0)
    assert abs(lag) < 0.03, f"sim time {1000 * lag:.0f} ms behind wall time after a stall"


def test_achieved_real_time_factor_stays_sane_across_a_reset(probe, rt_node):
    # Reset jumps sim time back to 0: the factor on /diagnostics must start over, not
    # report sim time run backwards (it once said -184 and warned "cannot keep up").
    factors = []

    def keep(msg):
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if "real_time_factor" in values:
                factors.append(float(values["real_time_factor"]))
    rt_node.create_subscription(rt.msg_type("diagnostic_msgs/msg/DiagnosticArray"),
                                "/diagnostics", keep, 10)
    probe.wait(1.6)  # > one diagnostics period of sim time to run back from
    factors.clear()
    assert probe.reset.call(rt.srv_type("std_srvs/srv/Trigger").Request(), 10).success
    assert spin_until(rt_node, lambda: len(factors) >= 2, 10)
    assert min(factors) >= 0.0, factors
