"""Closed loop over real rclpy: hand_sim and controller_node in separate processes, the
test's node sending /hand/joint_targets and judging /hand/joint_states against its own
reference (the controller's own error topic is not used as the oracle).

The sim runs at half real time: the controller is on sim time (use_sim_time), so each
control period gets twice its wall time, and the limits judge the control law, not how
busy the 2-core test machine is (a loaded host missed them at real time, by 2-3 control
periods of loop delay; the speed itself is bench/control_cycle.py's)."""

import numpy as np
import pytest

from hand_description import load_hand
from hand_runtime.testing import spin_until

J = load_hand("pupin").joint_names
INDEX = [J.index(f"index_{j}") for j in ("mcp", "pip", "dip")]
# Base postures from which a +0.5 rad step of one joint stays inside what the tendons can
# hold against the return springs (pip and dip tendons also flex the joints before them:
# the dip flexor has 7 mm at the pip against the pip flexor's 4 mm, so from pip 1.4 the
# dip step's transient already drives the pip flexor to its least tension, with a residual;
# from pip 1.5 it stays within reach).
STEPS = {"index_mcp": (1.0, 0.6, 0.0), "index_pip": (1.4, 0.4, 0.0),
         "index_dip": (1.5, 1.5, 0.0)}


@pytest.fixture(scope="module")
def sim(loop):
    with loop.sim_process("real_time_factor:=0.5") as proc:
        yield proc


@pytest.fixture
def probe(sim, rt_node, loop):
    probe = loop.Probe(rt_node)
    assert spin_until(rt_node, lambda: len(probe.states) > 0, 60), sim.output[-2000:]
    probe.reset()
    return probe


@pytest.mark.parametrize("joint", list(STEPS))
def test_index_step_settles_within_0_3_s(probe, joint, loop):
    # limits high enough that a single point is a step
    with loop.controller_process("max_velocity:=1000.0", "max_acceleration:=1000000.0") as ctl:
        assert spin_until(probe.node, lambda: len(probe.commands) > 10, 30), ctl.output[-3000:]
        base = np.array(STEPS[joint])
        names = [J[i] for i in INDEX]
        probe.send(names, [0.6], [base])
        probe.wait_sim(1.2)
        k = names.index(joint)
        step = base.copy()
        step[k] += 0.5
        t_step = probe.sim_time()
        probe.send(names, [0.0], [step])
        probe.wait_sim(0.8)
        stamps, qs = probe.history(t_step)
        err = np.abs(step[k] - qs[:, INDEX[k]])
        late = stamps[err >= 0.02]
        settle = (late[-1] - t_step) if len(late) else 0.0
        print(f"\n{joint} +0.5 rad step: settled to < 0.02 rad in {settle:.3f} s of sim "
              f"time, final error {err[-1]:.4f} rad")
        assert err[-1] < 0.02
        assert settle < 0.3, ctl.output[-2000:]


def test_closing_trajectory_rms_below_0_03_rad(probe, loop):
    with loop.controller_process() as ctl:
        assert spin_until(probe.node, lambda: len(probe.commands) > 10, 30), ctl.output[-3000:]
        rms = loop.track_closing(probe, 1.0)
        print(f"\n1 s closing of all fingers: RMS tracking error {rms:.4f} rad")
        assert rms < 0.03


def test_computed_torque_beats_pd_on_a_fast_closing(probe, loop):
    results = {}
    for mode in ("computed_torque", "pd"):
        probe.reset()
        with loop.controller_process(f"mode:={mode}") as ctl:
            assert spin_until(probe.node, lambda: len(probe.commands) > 10, 30), \
                ctl.output[-3000:]
            results[mode] = loop.track_closing(probe, 0.6)
        probe.commands.clear()
    print(f"\n0.6 s closing (drum speeds near the servo limit): RMS computed torque "
          f"{results['computed_torque']:.4f} rad, PD + gravity {results['pd']:.4f} rad")
    assert results["computed_torque"] < results["pd"]
