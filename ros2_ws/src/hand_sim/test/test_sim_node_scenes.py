"""sim_node processes with their own scenes and models (each test starts its own)."""

import signal
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from std_srvs.srv import Trigger

from hand_description import HandModel, load_hand
from hand_runtime.testing import spin_until, wait_for
from hand_sim.grasp_evaluation import evaluate_messages
from hand_sim.scripted_grasp import closing_targets

HAND = load_hand("pupin")
FINGER_MJCF = Path(__file__).with_name("two_link_finger.xml")  # not one of our hands
GRIPPER_MJCF = (Path(__file__).resolve().parents[2] / "hand_description" / "test" /
                "mjcf_hands" / "gripper2.xml")
TIMEOUT = 60.0


def test_sphere_grasp_holds_over_dds(rt_node, start_sim, make_probe):
    """The scripted grasp, driven and judged over the topics alone (/tf, tip wrenches), holds the sphere."""
    with start_sim("scene:=sphere") as proc:
        probe = make_probe(rt_node)
        assert probe.wait_for(lambda: "/hand/joint_states" in probe.latest), proc.output
        # Reset and paused, so the sphere has not rolled while discovery took its time.
        assert probe.reset(), proc.output
        assert probe.set_paused(True).success
        probe.command(HAND.servo_names, closing_targets(HAND))
        # the targets are applied while paused; one heard late only starts the grasp later
        probe.wait(0.2)
        probe.history.clear()
        assert probe.set_paused(False).success
        assert probe.wait_for(lambda: probe.sim_time() > 3.6), proc.output
        # the last /tf and tip wrenches of that time are heard too
        assert probe.wait_for(lambda: all(
            _stamp_s(probe.latest[f"/hand/{f}/tip_wrench"]) > 3.6 for f in HAND.finger_names)
            and _stamp_s(probe.latest["/tf"].transforms[0]) > 3.6), proc.output
    assert probe.latest["/hand/index/tip_wrench"].header.frame_id == "index_tip"
    result = evaluate_messages(
        probe.history["/tf"],
        {f: probe.history[f"/hand/{f}/tip_wrench"] for f in HAND.finger_names},
        HAND.finger_names)
    print("\n".join(result.lines()))
    assert result.holds, "\n".join(result.lines())


def _stamp_s(msg):
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def test_node_runs_a_foreign_mjcf(rt_node, start_sim, make_probe):
    """Any MJCF hand: its names are on the topics and its actuator pulls its tendon."""
    with start_sim(f"mjcf:={FINGER_MJCF}") as proc:
        probe = make_probe(rt_node)
        assert probe.wait_for(lambda: all(t in probe.latest for t in (
            "/hand/tendon_forces", "/hand/joint_states", "/hand/actuator_states"))), \
            proc.output
        assert list(probe.latest["/hand/joint_states"].name) == ["knuckle", "middle_joint"]
        assert list(probe.latest["/hand/tendon_forces"].name) == ["flexor"]
        assert list(probe.latest["/hand/actuator_states"].name) == ["flexor_motor"]
        probe.command(["flexor_motor"], [-5.0])
        assert probe.wait_for(lambda: probe.latest["/hand/tendon_forces"].effort[0] > 0), \
            proc.output


def test_node_runs_an_mjcf_hand_at_its_own_timestep(rt_node, start_sim, make_probe):
    """mjcf:= a two-finger gripper that is none of ours (hand_description's test fixture):
    its joint, tendon and actuator names are on the topics, and it runs at the 2 ms its
    model gives (one /clock per physics step, 2 ms apart), as the start-up log says."""
    gripper = HandModel.from_mjcf(GRIPPER_MJCF)
    with start_sim(f"mjcf:={GRIPPER_MJCF}") as proc:
        probe = make_probe(rt_node)
        assert probe.wait_for(lambda: all(t in probe.latest for t in (
            "/hand/tendon_forces", "/hand/joint_states", "/hand/actuator_states"))
            and len(probe.history.get("/clock", ())) > 50), proc.output
        assert list(probe.latest["/hand/joint_states"].name) == gripper.joint_names == [
            "wrist", "left_mcp", "left_pip", "right_mcp", "right_pip"]
        assert list(probe.latest["/hand/tendon_forces"].name) == gripper.tendon_names
        assert list(probe.latest["/hand/actuator_states"].name) == gripper.servo_names
        clock = np.array([m.clock.sec * 1_000_000_000 + m.clock.nanosec
                          for m in probe.history["/clock"]])
    # (messages lost on the way only make some gaps longer)
    gaps = np.diff(clock)
    assert gaps.min() == pytest.approx(2_000_000, abs=1_000), np.unique(gaps)[:5]
    assert "physics timestep 0.002 s (500 Hz, the model's own)" in proc.output, proc.output


def test_bad_parameters_exit_2(start_sim):
    """An unknown scene or a negative rate: exit code 2 and a message naming it."""
    with start_sim("scene:=teapot") as proc:
        proc.proc.wait(timeout=60)
    assert proc.proc.returncode == 2 and "teapot" in proc.output
    with start_sim("physics_rate:=-5.0") as proc:
        proc.proc.wait(timeout=60)
    assert proc.proc.returncode == 2 and "physics_rate" in proc.output


def test_says_when_it_cannot_keep_up(rt_node, start_sim):
    """Asked for 100x real time, it reports the factor it achieves on /diagnostics and in its log."""
    got = []
    rt_node.create_subscription(DiagnosticArray, "/diagnostics", got.append, 10)
    with start_sim("real_time_factor:=100.0", "diagnostics_period:=0.5") as proc:
        assert spin_until(rt_node, lambda: len(got) >= 4 and "cannot keep up" in
                          got[-1].status[0].message, TIMEOUT), proc.output
        assert wait_for(lambda: "cannot keep up: real-time factor" in proc.output, TIMEOUT)
    status = got[-1].status[0]
    values = {kv.key: kv.value for kv in status.values}
    assert status.level == DiagnosticStatus.WARN
    assert 0.0 < float(values["real_time_factor"]) < 100.0
    # stamped in sim time, as every other topic of the simulator (not wall time)
    stamp = got[-1].header.stamp.sec + 1e-9 * got[-1].header.stamp.nanosec
    assert stamp == pytest.approx(float(values["sim_time"]), abs=1.5e-3)
    assert {f"{f}_tip_self_contact_N" for f in HAND.finger_names} <= set(values)


def _sphere_in_world(probe):
    from hand_sim.grasp_evaluation import tf_transforms, world_poses
    return world_poses(tf_transforms(probe.latest["/tf"]))["sphere"][0]


def test_presented_sphere_is_held_until_sim_release_object(rt_node, start_sim, make_probe):
    """present:=true holds the sphere until sim/release_object, then it falls; a second release says so."""
    with start_sim("scene:=sphere", "present:=true") as proc:
        probe = make_probe(rt_node)
        release = rt_node.create_client(Trigger, "/hand/sim/release_object")
        assert probe.wait_for(lambda: "/tf" in probe.latest), proc.output
        start = _sphere_in_world(probe)
        t0 = _stamp_s(probe.latest["/tf"].transforms[0])
        assert probe.wait_for(lambda: _stamp_s(probe.latest["/tf"].transforms[0]) > t0 + 1.5), \
            proc.output
        assert np.linalg.norm(_sphere_in_world(probe) - start) < 0.001  # loose: ~60 mm
        first = probe.call(release, Trigger.Request())
        assert first.success and "released sphere at sim time" in first.message, first
        held_at = _sphere_in_world(probe)
        t1 = _stamp_s(probe.latest["/tf"].transforms[0])
        assert probe.wait_for(lambda: _stamp_s(probe.latest["/tf"].transforms[0]) > t1 + 1.0), \
            proc.output
        assert np.linalg.norm(_sphere_in_world(probe) - held_at) > 0.02
        again = probe.call(release, Trigger.Request())
        assert not again.success and "nothing to release" in again.message


def test_release_after_lets_go_at_that_sim_time(start_sim):
    """release_after:=1.0 lets go of the presented sphere at 1 s of sim time, and says so."""
    with start_sim("scene:=sphere", "present:=true", "release_after:=1.0") as proc:
        assert wait_for(lambda: "released sphere at sim time 1.0" in proc.output, TIMEOUT), \
            proc.output
        assert "(release_after 1 s)" in proc.output


def test_negative_release_after_is_refused_clearly(start_sim):
    """A negative release_after: a one-line reason, no traceback."""
    with start_sim("scene:=sphere", "present:=true", "release_after:=-1.0") as proc:
        assert wait_for(lambda: proc.proc.poll() is not None, TIMEOUT), proc.output
    assert "release_after must be >= 0" in proc.output, proc.output[-2000:]
    assert "Traceback" not in proc.output



@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGINT, signal.SIGTERM])
def test_stops_cleanly_on_a_signal(rt_node, start_sim, make_probe, sig):
    """SIGINT or SIGTERM while stepping and publishing: exit code 0, no traceback."""
    # the node leaves signals to rclpy, through run_node
    with start_sim() as proc:
        probe = make_probe(rt_node)
        assert probe.wait_for(lambda: len(probe.history.get("/clock", [])) > 50), proc.output
        proc.proc.send_signal(sig)
        assert wait_for(lambda: proc.proc.poll() is not None, TIMEOUT), proc.output
    assert proc.proc.returncode == 0, proc.output[-3000:]
    assert "Traceback" not in proc.output, proc.output[-3000:]


def test_clock_rate_sets_the_clock_period(rt_node, start_sim, make_probe):
    """clock_rate:=100 gives /clock every 10 ms of sim time, on the grid and increasing."""
    with start_sim("clock_rate:=100.0") as proc:
        probe = make_probe(rt_node)
        assert probe.wait_for(lambda: len(probe.history.get("/clock", [])) > 30), proc.output
    clocks = np.array([c.clock.sec * 10**9 + c.clock.nanosec for c in probe.history["/clock"]])
    assert np.all(np.abs((clocks + 5_000_000) % 10_000_000 - 5_000_000) <= 1000), clocks[:20]
    assert np.all(np.diff(clocks) > 0)
