"""sim_node processes with their own scenes and models (each test starts its own)."""

from pathlib import Path

import numpy as np
import pytest

import hand_runtime as rt

from hand_runtime.testing import spin_until, wait_for
from hand_description import load_hand
from hand_sim.grasp_evaluation import evaluate_messages
from hand_sim.scripted_grasp import closing_targets

HAND = load_hand("pupin")
FINGER_MJCF = Path(__file__).with_name("two_link_finger.xml")  # not one of our hands



def test_sphere_grasp_holds_over_dds(rt_node, start_sim, make_probe):
    """The scripted grasp, driven and judged over the topics alone (as the demo does):
    /tf gives the sphere relative to the palm, tip_wrench the fingertip forces."""
    with start_sim("scene:=sphere") as proc:
        probe = make_probe(rt_node)
        assert spin_until(rt_node, lambda: "/hand/joint_states" in probe.latest, 30)
        # Paused and reset, so the sphere has not rolled while discovery took its time.
        assert probe.pause.wait_for_service(10)
        probe.pause.call(rt.srv_type("std_srvs/srv/SetBool").Request(data=True), 10)
        probe.reset.call(rt.srv_type("std_srvs/srv/Trigger").Request(), 10)
        probe.command(HAND.servo_names, closing_targets(HAND))
        probe.wait(0.2)
        probe.history.clear()
        probe.pause.call(rt.srv_type("std_srvs/srv/SetBool").Request(data=False), 10)
        assert spin_until(rt_node, lambda: _sim_time(probe) > 3.6, 60), proc.output
        probe.wait(0.2)
    assert probe.latest["/hand/index/tip_wrench"].header.frame_id == "index_tip"
    result = evaluate_messages(
        probe.history["/tf"],
        {f: probe.history[f"/hand/{f}/tip_wrench"] for f in HAND.finger_names},
        HAND.finger_names)
    print("\n".join(result.lines()))
    assert result.holds, "\n".join(result.lines())


def _sim_time(probe):
    clock = probe.latest.get("/clock")
    return clock.clock.sec + 1e-9 * clock.clock.nanosec if clock else 0.0


def test_node_runs_a_foreign_mjcf(rt_node, start_sim, make_probe):
    with start_sim(f"mjcf:={FINGER_MJCF}") as proc:
        probe = make_probe(rt_node)
        assert spin_until(rt_node, lambda: "/hand/tendon_forces" in probe.latest, 30), proc.output
        probe.wait(0.3)
        assert list(probe.latest["/hand/joint_states"].name) == ["knuckle", "middle_joint"]
        assert list(probe.latest["/hand/tendon_forces"].name) == ["flexor"]
        assert list(probe.latest["/hand/actuator_states"].name) == ["flexor_motor"]
        probe.command(["flexor_motor"], [-5.0])
        probe.wait(1.0)
        assert probe.latest["/hand/tendon_forces"].effort[0] > 0


def test_bad_parameters_exit_2(start_sim):
    with start_sim("scene:=teapot") as proc:
        proc.proc.wait(timeout=60)
    assert proc.proc.returncode == 2 and "teapot" in proc.output
    with start_sim("physics_rate:=-5.0") as proc:
        proc.proc.wait(timeout=60)
    assert proc.proc.returncode == 2 and "physics_rate" in proc.output


def test_says_when_it_cannot_keep_up(rt_node, start_sim):
    """Asked for 100x real time, it reports the factor it achieves, on /diagnostics and
    in a log line."""
    got = []
    rt_node.create_subscription(rt.msg_type("diagnostic_msgs/msg/DiagnosticArray"),
                                "/diagnostics", got.append, 10)
    with start_sim("real_time_factor:=100.0", "diagnostics_period:=0.5") as proc:
        assert spin_until(rt_node, lambda: len(got) >= 4, 30), proc.output
    status = got[-1].status[0]
    values = {kv.key: kv.value for kv in status.values}
    assert status.level == status.WARN and "cannot keep up" in status.message
    assert 1.0 < float(values["real_time_factor"]) < 100.0
    assert "cannot keep up: real-time factor" in proc.output
    # stamped in sim time, as every other topic of the simulator (not wall time)
    stamp = got[-1].header.stamp.sec + 1e-9 * got[-1].header.stamp.nanosec
    assert stamp == pytest.approx(float(values["sim_time"]), abs=1.5e-3)
    assert {f"{f}_tip_self_contact_N" for f in HAND.finger_names} <= set(values)


def _sphere_in_world(probe):
    from hand_sim.grasp_evaluation import tf_transforms, world_poses
    return world_poses(tf_transforms(probe.latest["/tf"]))["sphere"][0]


def test_presented_sphere_is_held_until_sim_release_object(rt_node, start_sim, make_probe):
    """present:=true: the sphere stays on the open hand until /hand/sim/release_object,
    then falls off it; a second release says there is nothing to release."""
    trigger = rt.srv_type("std_srvs/srv/Trigger")
    with start_sim("scene:=sphere", "present:=true") as proc:
        probe = make_probe(rt_node)
        release = rt_node.create_client(trigger, "/hand/sim/release_object")
        assert spin_until(rt_node, lambda: "/tf" in probe.latest, 30), proc.output
        start = _sphere_in_world(probe)
        t0 = _sim_time(probe)
        assert spin_until(rt_node, lambda: _sim_time(probe) > t0 + 1.5, 60), proc.output
        assert np.linalg.norm(_sphere_in_world(probe) - start) < 0.001  # loose: ~60 mm
        assert release.wait_for_service(10)
        first = release.call(trigger.Request(), 10)
        assert first.success and "released sphere at sim time" in first.message, first
        held_at, t1 = _sphere_in_world(probe), _sim_time(probe)
        assert spin_until(rt_node, lambda: _sim_time(probe) > t1 + 1.0, 60), proc.output
        probe.wait(0.1)
        assert np.linalg.norm(_sphere_in_world(probe) - held_at) > 0.02
        again = release.call(trigger.Request(), 10)
        assert not again.success and "nothing to release" in again.message


def test_release_after_lets_go_at_that_sim_time(rt_node, start_sim, make_probe):
    with start_sim("scene:=sphere", "present:=true", "release_after:=1.0") as proc:
        probe = make_probe(rt_node)
        assert spin_until(rt_node, lambda: "released sphere at sim time 1.0" in proc.output,
                          60), proc.output
        assert "(release_after 1 s)" in proc.output


def test_negative_release_after_is_refused_clearly(start_sim):
    with start_sim("scene:=sphere", "present:=true", "release_after:=-1.0") as proc:
        assert wait_for(lambda: proc.proc.poll() is not None, 60), proc.output
    assert "release_after must be >= 0" in proc.output, proc.output[-2000:]
    assert "Traceback" not in proc.output

