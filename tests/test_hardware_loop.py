"""The controller closes the loop through the servo bus bridge (issue 13): hardware.launch.yaml
with emulated:=true under `hand launch`: emulator_node (gateway, 23 Futaba servos, the MuJoCo
hand) in one process, serving an slcan adapter on a pseudo-terminal, bridge_node on it over
python-can's real slcan interface, controller_node on the bridge's estimates. An index-finger
step settles, and the bridge's estimates agree with the emulator's MuJoCo truth
(/hand/emulator/*), an oracle the bridge and the controller never see."""

from __future__ import annotations

import time

import numpy as np
import pytest

from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from hand_description import load_hand
from hand_runtime.testing import NodeProcess, wait_for
from launch_system import HAND, Probe

JS = "sensor_msgs/msg/JointState"
MODEL = load_hand("pupin")
MCP = MODEL.joint_names.index("index_mcp")
STEP = 0.4           # rad, the index MCP set-point step
SETTLE_TOL = 0.05    # rad, |estimate - target| once settled
SETTLE_S = 3.0       # s from the step to settled (set-point approach at 3 rad/s + settling)
# The test proves the step settles where the truth is, not how fast (speed is a benchmark:
# a loaded machine delays the bridge's estimates by 100s of ms); a loop that does not close
# never settles at all. The settling time is printed against SETTLE_S.
SETTLE_TIMEOUT_S = 15.0
TRUTH_TOL = 0.05     # rad, |estimate - truth| for every joint (issue 13)
TENSION_TOL = 0.15   # relative, |estimated - true| tension of every taut tendon (issue 13)
REST_RATE = 0.05     # rad/s: the finger is at rest (estimated, and true) once settled
# The absolute floor of the tension tolerance: the "within 15 %" read as a metrology
# spec, "15 % of reading or the sensor's resolution, whichever is greater". A servo reports
# its speed in steps of 1 deg/s (memory 2Eh), so a drum turning slower than one step reads
# still, while its drag (the torque-speed line, stall torque / no-load speed, seed
# 003_9124894946db046b Table 1) already takes up to b * 1 deg/s of motor torque that no
# current reading can tell from the cable's pull: 0.31 N at the 10 mm drum. For a 1 N
# tendon (the controller's least tension) 15 % is 0.15 N, below what the servo can resolve;
# from 2 N up the 15 % governs, as the issue says.
TENSION_FLOOR = np.radians(1.0) * MODEL.servo_torque / MODEL.servo_speed / MODEL.drum_radius


def _t(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


@pytest.fixture(scope="module")
def probe():
    probe = Probe("hardware_loop_probe")
    for topic in ("/hand/joint_states", "/hand/tendon_forces", "/hand/emulator/joint_states",
                  "/hand/emulator/tendon_forces", "/hand/controller/state",
                  "/hand/actuator_commands"):
        probe.watch(topic, JS, keep=True)
    yield probe.start()
    probe.close()


@pytest.fixture(scope="module")
def hardware(probe, tmp_path_factory):
    link = tmp_path_factory.mktemp("hwloop") / "can0"
    with NodeProcess([HAND, "launch", "hand_bringup", "hardware.launch.yaml", "emulated:=true",
                      "record:=false", f"link:={link}"]) as launch:
        ok = wait_for(lambda: len(probe.times("/hand/controller/state")) > 20
                      and len(probe.times("/hand/emulator/joint_states")) > 20
                      or launch.proc.poll() is not None, 60)
        assert ok and launch.proc.poll() is None, launch.output[-4000:]
        yield launch
        launch.stop(timeout=20)
    assert "Traceback" not in launch.output, launch.output[-4000:]


def _nearest(messages, stamp):
    return min(messages, key=lambda m: abs(_t(m) - stamp))


def test_index_step_settles_through_the_bridge_on_the_emulators_truth(hardware, probe):
    """An index MCP step through the bus settles at the target, and once settled the
    bridge's joint and tension estimates match the emulator's MuJoCo truth."""
    time.sleep(1.0)  # the controller holds the start posture
    start = probe.messages("/hand/joint_states")[-1]
    lo, hi = MODEL.joint_limits[MCP]
    target = float(np.clip(start.position[MCP] + STEP, lo + 0.05, hi - 0.05))
    assert abs(target - start.position[MCP]) > 0.3, (start.position[MCP], lo, hi)

    traj = JointTrajectory(joint_names=["index_mcp"])
    point = JointTrajectoryPoint(positions=[target])
    traj.points = [point]
    pub = probe.node.create_publisher(JointTrajectory,
                                      "/hand/joint_targets", 10)
    # Published until the controller's tracking error shows the new set point arrived.
    stepped = time.monotonic()
    assert wait_for(lambda: pub.publish(traj) or any(
        abs(m.position[MCP]) > 0.1 for m in probe.messages("/hand/controller/state", stepped)),
        5, interval=0.1), hardware.output[-3000:]

    # Settled: for half a second every estimate within SETTLE_TOL of the target, the
    # bridge's estimated rate below REST_RATE and the estimates moved less than REST_RATE
    # would in that time. Within the band alone is not settled: the last few hundredths of
    # a radian of a step are a slow creep (the loop's gain at a small error on a
    # friction-bound finger), and a finger still creeping is not where its tensions are
    # meant to be compared (its drums still move, so their drag is in the currents). The
    # estimated rate alone misses a creep slower than one step of the drums' speed reading
    # (1 deg/s): the positions' spread catches it.
    def off(m) -> bool:
        return abs(m.position[MCP] - target) >= SETTLE_TOL or abs(m.velocity[MCP]) >= REST_RATE

    def settled() -> bool:
        # judged by the estimates' own stamps, and on as few as 3 of them: a loaded machine
        # slows the bridge's joint_states to 5-11 Hz (seen in make test-stress): no defect
        recent = probe.messages("/hand/joint_states", time.monotonic() - 1.0)
        recent = [m for m in recent if _t(m) >= _t(recent[-1]) - 0.5] if recent else []
        spread = np.ptp([m.position[MCP] for m in recent]) if recent else np.inf
        span = _t(recent[-1]) - _t(recent[0]) if recent else 0.0
        return (len(recent) >= 3 and span >= 0.15 and not any(off(m) for m in recent)
                and spread < REST_RATE * 0.5)

    wait_for(settled, SETTLE_TIMEOUT_S)
    # the first estimate after which the MCP stayed settled (measured, printed)
    after = list(zip(probe.times("/hand/joint_states", stepped),
                     probe.messages("/hand/joint_states", stepped)))
    outside = [t for t, m in after if off(m)]
    settle_s = (max(outside) if outside else stepped) - stepped
    rate = len(probe.times("/hand/joint_states", time.monotonic() - 1.0))
    print(f"index_mcp step {start.position[MCP]:.3f} -> {target:.3f} rad: last estimate off by "
          f">= {SETTLE_TOL} rad or moving >= {REST_RATE} rad/s {settle_s:.2f} s after the step; "
          f"bridge joint_states at {rate} Hz ({settle_s / SETTLE_S:.2f} of the {SETTLE_S} s goal)")
    assert settled(), (settle_s, [
        round(m.position[MCP], 3) for m in probe.messages("/hand/joint_states", stepped)][::5],
        hardware.output[-3000:])

    # Estimates against the emulator's MuJoCo truth stamped nearest to them.
    est = probe.messages("/hand/joint_states")[-1]
    truth = _nearest(probe.messages("/hand/emulator/joint_states"), _t(est))
    assert abs(_t(truth) - _t(est)) < 0.05
    assert abs(truth.position[MCP] - target) < SETTLE_TOL + TRUTH_TOL
    assert abs(truth.velocity[MCP]) < REST_RATE, "the finger did not come to rest"
    err = np.abs(np.array(est.position) - np.array(truth.position))
    print(f"|estimate - truth|: max {err.max():.4f} rad ({MODEL.joint_names[err.argmax()]}), "
          f"index_mcp {err[MCP]:.4f} rad")
    worst = MODEL.joint_names[err.argmax()]
    assert err.max() < TRUTH_TOL, (f"{worst}: estimate {est.position[err.argmax()]:.3f}, true "
                                   f"{truth.position[err.argmax()]:.3f} rad", {
                                       n: e for n, e in zip(MODEL.joint_names, err.round(3))
                                       if e > 0.01})

    # Tensions of the settled finger: the median over its last 0.5 s of estimates against
    # the median of the truth over the same stamps, so one estimate from a late bus read
    # (a loaded machine) is not taken for the estimator's error.
    last = _t(probe.messages("/hand/tendon_forces")[-1])
    est_fs = [m for m in probe.messages("/hand/tendon_forces") if _t(m) > last - 0.5]
    true_fs = [m for m in probe.messages("/hand/emulator/tendon_forces")
               if _t(est_fs[0]) <= _t(m) <= _t(est_fs[-1])] or [
                   _nearest(probe.messages("/hand/emulator/tendon_forces"), _t(est_fs[-1]))]
    f_est = np.median([m.effort for m in est_fs], axis=0)
    f_true = np.median([m.effort for m in true_fs], axis=0)
    taut = f_true > 1.0
    assert taut.sum() >= 4, f_true  # at least the index finger's own tendons
    err_f = np.abs(f_est[taut] - f_true[taut])
    allowed = np.maximum(TENSION_TOL * f_true[taut], TENSION_FLOOR)
    print(f"tensions: {taut.sum()} taut tendons, max relative error "
          f"{(err_f / f_true[taut]).max():.3f}, max error / allowed {(err_f / allowed).max():.2f}")
    assert (err_f < allowed).all(), {
        n: f"estimate {e:.2f} N, true {t:.2f} N, allowed {a:.2f} N" for n, e, t, a, bad in zip(
            np.array(MODEL.tendon_names)[taut], f_est[taut], f_true[taut], allowed,
            err_f >= allowed) if bad}
