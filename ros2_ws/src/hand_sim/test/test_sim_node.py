"""sim_node in its own process, driven and observed over real rclpy (Fast DDS) on loopback.

Every wait is on a condition (sim time reached, a state seen) with a generous timeout, so
a slow or loaded machine makes a test slower, not red."""

import os
import signal

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.srv import DescribeParameters, SetParameters
from rclpy.parameter import Parameter
from std_msgs.msg import Bool

from hand_description import load_hand

HAND = load_hand("pupin")
PUBLISH_PERIOD_NS = 4_000_000  # 250 Hz of sim time
PHYSICS_STEP_NS = 1_000_000  # 1 kHz


@pytest.fixture(scope="module")
def sim(start_sim):
    with start_sim("scene:=empty") as proc:
        yield proc
    assert proc.proc.returncode == 0, proc.output[-3000:]
    assert "Traceback" not in proc.output, proc.output[-3000:]


@pytest.fixture
def probe(sim, rt_node, make_probe):
    probe = make_probe(rt_node)
    assert probe.wait_for(lambda: "/hand/joint_states" in probe.latest), sim.output
    assert probe.reset(), sim.output
    assert probe.wait_for(lambda: "/hand/joint_states" in probe.latest
                          and "/hand/actuator_states" in probe.latest), sim.output
    return probe


def _stamps(messages):
    return np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in messages])


def _off_grid(stamps_ns, period_ns):
    """How far each stamp is from the nearest multiple of the period, ns."""
    return np.abs((stamps_ns + period_ns // 2) % period_ns - period_ns // 2)


def test_names_and_sim_time_stamps(probe):
    """State topics carry the hand's names in order, stamped in sim time: on the period grid, increasing."""
    # counts and spacing are not checked (issue 26): a stall caught up or a dropped message is no
    # defect; the three state topics and the wrenches share sim steps
    history = probe.history
    assert probe.wait_for(lambda: len(history.get("/hand/joint_states", [])) >= 50
                          and len(history.get("/clock", [])) >= 50)
    assert list(probe.latest["/hand/joint_states"].name) == HAND.joint_names
    assert list(probe.latest["/hand/tendon_forces"].name) == HAND.tendon_names
    assert list(probe.latest["/hand/actuator_states"].name) == HAND.servo_names
    joints = _stamps(history["/hand/joint_states"])
    assert np.all(_off_grid(joints, PUBLISH_PERIOD_NS) <= 1000), joints[:20]
    assert np.all(np.diff(joints) > 0), joints[:20]
    assert joints[0] >= PUBLISH_PERIOD_NS  # since the reset: sim time from 0
    for topic in ("/hand/tendon_forces", "/hand/actuator_states", "/hand/index/tip_wrench"):
        stamps = _stamps(history[topic])
        assert np.all(_off_grid(stamps, PUBLISH_PERIOD_NS) <= 1000), topic
        assert np.all(np.diff(stamps) > 0), topic
        assert set(stamps) & set(joints), topic  # published together, per sim step
    clocks = np.array([c.clock.sec * 10**9 + c.clock.nanosec for c in history["/clock"]])
    assert np.all(_off_grid(clocks, PHYSICS_STEP_NS) <= 1000) and np.all(np.diff(clocks) > 0)


def test_drum_targets_flex_the_index_finger(probe):
    """Drum-angle targets on actuator_commands pull the index finger's tendons: it flexes."""
    before = probe.joints()["index_mcp"]
    probe.command(["index_mcp_servo", "index_pip_servo"], [2.0, 1.5])
    assert probe.wait_for(lambda: probe.joints()["index_mcp"] > before + 0.5
                          and probe.joints()["index_pip"] > 0.1), probe.joints()


def test_tensions_are_k_times_stretch_and_zero_when_slack(probe):
    """Tendon tension is k * (drum r * theta - excursion) of the same sim step, and zero when slack."""
    probe.command(["index_mcp_servo"], [1.5])
    assert probe.wait_sim(1.5)
    servos = {int(s): m for s, m in zip(_stamps(probe.history["/hand/actuator_states"]),
                                        probe.history["/hand/actuator_states"])}
    tendon = next(m for m in reversed(probe.history["/hand/tendon_forces"])
                  if int(_stamps([m])[0]) in servos)
    theta = np.asarray(servos[int(_stamps([tendon])[0])].position[: HAND.n_tendons])
    stretch = HAND.drum_radius * theta - np.asarray(tendon.position)
    tension = np.asarray(tendon.effort)
    assert np.all(tension >= 0)
    taut = stretch > 1e-4
    assert taut[HAND.tendon_names.index("index_mcp_tendon")]
    np.testing.assert_allclose(tension[taut], HAND.spring_stiffness * stretch[taut], rtol=0.01)
    assert np.all(tension[stretch < 0] == 0)


def test_estop_relaxes_the_hand(probe):
    """A latched estop makes the servos limp and the flexed fingers fall open; its release is obeyed."""
    finger_joints = HAND.joint_names[:20]
    probe.command(HAND.servo_names[:20], [2.0] * 20)
    assert probe.wait_sim(1.5)
    flexed = sum(probe.joints()[n] for n in finger_joints)
    assert flexed > 1.0
    try:
        probe.estop.publish(Bool(data=True))
        assert probe.wait_for(
            lambda: sum(probe.joints()[n] for n in finger_joints) < 0.3 * flexed
            and np.all(np.asarray(probe.latest["/hand/actuator_states"].effort) == 0)), \
            probe.joints()
    finally:
        probe.estop.publish(Bool(data=False))
    # obeyed again once the release is heard (until then commands are ignored: resent)
    held = probe.servos()["index_mcp_servo"]
    target = 2.0 if abs(held - 1.0) < 0.5 else 1.0
    assert probe.wait_for(lambda: probe.command(["index_mcp_servo"], [target])
                          or abs(probe.servos()["index_mcp_servo"] - target) < 0.1)


def test_reset_restores_the_initial_posture(probe):
    """sim/reset puts sim time back to 0 and the hand in its initial posture."""
    initial = probe.joints()
    probe.command(HAND.servo_names[:20], [2.5] * 20)
    assert probe.wait_for(lambda: probe.joints()["middle_mcp"] > initial["middle_mcp"] + 0.3)
    assert probe.reset()
    assert probe.wait_for(lambda: "/hand/joint_states" in probe.latest
                          and "/clock" in probe.latest)
    first = probe.history["/hand/joint_states"][0]  # the first published after the reset
    assert first.header.stamp.sec == 0 and first.header.stamp.nanosec < 200_000_000
    now = dict(zip(first.name, first.position))
    assert max(abs(now[n] - initial[n]) for n in HAND.joint_names) < 0.02


def test_bad_commands_change_nothing(probe):
    """NaN, unknown names, wrong lengths and out-of-order stamps move no servo; a later valid one does."""
    before = probe.servos()
    probe.command(["index_mcp_servo"], [float("nan")])
    probe.command(["no_such_servo"], [1.0])
    probe.command(["index_mcp_servo", "index_pip_servo"], [1.0])  # wrong length
    probe.command(["index_pip_servo"], [0.0], stamp_sec=100)  # its rest target: accepted
    probe.command(["index_mcp_servo"], [3.0], stamp_sec=99)  # out of order: refused
    # in order after the others (one publisher, reliable): once it is obeyed, they were
    # all handled
    probe.command(["ring_mcp_servo"], [1.0], stamp_sec=101)
    assert probe.wait_for(lambda: probe.servos()["ring_mcp_servo"] > 0.8), probe.servos()
    assert probe.wait_sim(0.5)  # the refused targets would have been reached by now
    after = probe.servos()
    for name in HAND.servo_names:
        # 0.05 rad: the ring finger's pull sways the wrist servos by ~0.01 rad; a refused
        # target taken would have moved a servo by 1 rad or more
        if not name.startswith("ring_"):
            assert after[name] == pytest.approx(before[name], abs=0.05), name


def _physics_status(diags):
    """(values, heard index) of each /hand/hand_sim physics status on /diagnostics."""
    return [({kv.key: kv.value for kv in st.values}, i) for i, d in enumerate(diags)
            for st in d.status if st.name == "/hand/hand_sim: physics"]


def test_pause_stops_sim_time(probe):
    """While paused no sim time passes (/diagnostics says so twice), then it goes on from there."""
    diags = []
    probe.node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)
    assert probe.wait_sim(0.1)
    try:
        reply = probe.set_paused(True)
        assert reply is not None and reply.message == "paused"
        start = len(diags)

        def paused_twice():
            return [v for v, i in _physics_status(diags)
                    if i >= start and v["paused"] == "true"][-2:]
        # two statuses a diagnostics period (1 s of wall time) apart, both paused
        assert probe.wait_for(lambda: len(paused_twice()) == 2)
        first, second = paused_twice()
        assert first["sim_time"] == second["sim_time"]
        paused_at = float(second["sim_time"])
    finally:
        reply = probe.set_paused(False)
    assert reply is not None and reply.success and reply.message == "running"
    # the first /clock past the paused time follows it by a step, not by the wall time
    # paused (older ones in the probe's queue were sent before the pause)
    assert probe.wait_for(lambda: probe.sim_time() > paused_at + 0.0015)
    resumed = next(c for c in probe.history["/clock"]
                   if c.clock.sec + 1e-9 * c.clock.nanosec > paused_at + 0.0015)
    assert resumed.clock.sec + 1e-9 * resumed.clock.nanosec - paused_at < 0.1


def _set_param(probe, name, value):
    client = probe.node.create_client(SetParameters, "/hand/hand_sim/set_parameters")
    request = SetParameters.Request(
        parameters=[Parameter(name, value=value).to_parameter_msg()])
    response = probe.call(client, request)
    assert response is not None, f"no reply setting {name}"
    return response.results[0]


def test_real_time_factor_changes_at_run_time(probe):
    """real_time_factor set at run time paces sim time to it; start-only parameters are read-only."""
    # 0.5 (half as fast as wall time) is what a loaded machine still gives, unlike a factor above 1
    try:
        assert _set_param(probe, "real_time_factor", 0.5).successful
        assert probe.wait_sim(0.1)
        # between the least-delayed /clock samples of two windows: a probe not scheduled
        # for a while hears stale samples late, which would read as a slow sim
        wall0, sim0 = probe.least_delayed(probe.clock_samples[-1][0] - 0.3, 0.5)
        assert probe.wait_sim(1.0)
        wall1, sim1 = probe.least_delayed(probe.clock_samples[-1][0] - 0.3, 0.5)
        factor = (sim1 - sim0) / (wall1 - wall0)
        assert 0.4 < factor < 0.6, factor
    finally:
        assert _set_param(probe, "real_time_factor", 1.0).successful
    for name, value in (("scene", "box"), ("physics_rate", 500.0), ("preset", "human22")):
        refused = _set_param(probe, name, value)
        assert not refused.successful
        assert refused.reason == f"Trying to set a read-only parameter: {name}."
    describe = probe.node.create_client(DescribeParameters,
                                        "/hand/hand_sim/describe_parameters")
    described = probe.call(describe, DescribeParameters.Request(
        names=["scene", "physics_rate", "preset", "real_time_factor"]))
    assert [d.read_only for d in described.descriptors] == [True, True, True, False]


def test_sim_time_catches_up_after_a_stall(probe, sim):
    """After a 200 ms stall (SIGSTOP) sim time catches up with wall time instead of keeping the lag."""
    # A loaded machine may stall the sim past MAX_LAG_S as well: that time is given up by
    # design and reported as dropped_lag_s on /diagnostics, so it is not counted as lag.
    dropped = []

    def keep(msg):
        for status in msg.status:
            if status.name == "/hand/hand_sim: physics":
                dropped.append(float({kv.key: kv.value for kv in status.values}["dropped_lag_s"]))
    probe.node.create_subscription(DiagnosticArray, "/diagnostics", keep, 10)
    assert probe.wait_for(lambda: dropped) and probe.wait_sim(0.5)
    dropped0 = dropped[-1]
    wall0, sim0 = probe.least_delayed(probe.clock_samples[-1][0] - 0.5)
    os.kill(sim.proc.pid, signal.SIGSTOP)
    probe.wait(0.2)
    os.kill(sim.proc.pid, signal.SIGCONT)

    def lag():
        """Wall time minus sim time since before the stall, over the last 0.5 s heard,
        less what the sim reports it gave up since."""
        point = probe.least_delayed(probe.clock_samples[-1][0] - 0.5)
        return (point[0] - wall0) - (point[1] - sim0) - (dropped[-1] - dropped0)

    # Caught up means within half the stall: a sim that kept the lag is 200 ms behind,
    # while a probe starved by a loaded machine hears every /clock some 10-50 ms late.
    assert probe.wait_sim(0.7)  # past the stall: 0.5 s windows after it only
    assert probe.wait_for(lambda: abs(lag()) < 0.1), \
        f"sim time {1000 * lag():.0f} ms behind wall time after a 200 ms stall"


def test_achieved_real_time_factor_stays_sane_across_a_reset(probe, rt_node):
    """After a reset the achieved factor on /diagnostics starts over instead of going negative."""
    # reset jumps sim time back to 0 (the factor once said -184 and warned "cannot keep up")
    factors = []

    def keep(msg):
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if "real_time_factor" in values:
                factors.append(float(values["real_time_factor"]))
    rt_node.create_subscription(DiagnosticArray, "/diagnostics", keep, 10)
    assert probe.wait_sim(1.6)  # > one diagnostics period of sim time to run back from
    assert probe.wait_for(lambda: factors)
    factors.clear()
    assert probe.reset()
    assert probe.wait_for(lambda: len(factors) >= 2)
    assert min(factors) >= 0.0, factors
