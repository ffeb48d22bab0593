"""When the demo lets go: after the demonstrated grasp has closed and the robot's joints
have settled (or at the latest time), once; the phase then ends 2 s later."""

from types import SimpleNamespace

import pytest

from hand_bringup import demo


class _Node:
    def create_subscription(self, *args, **kwargs):
        return None


def _joints(t, speed):
    sec = int(t)
    return SimpleNamespace(header=SimpleNamespace(stamp=SimpleNamespace(
        sec=sec, nanosec=int(round((t - sec) * 1e9)))), velocity=[0.0, speed])


def _run(speeds, latest=5.0):
    """Feed joint states every 4 ms from t = 0 (the demonstrator's first frame); the sim
    time release_due first says yes."""
    watch = demo.PhaseWatch(_Node())
    watch.truth_frames = 1
    for k, speed in enumerate(speeds):
        watch._joints(_joints(0.004 * (k + 1), speed))
        if watch.release_due(latest):
            return watch, watch.demonstrated()
    return watch, None


def test_release_waits_for_the_close_then_for_the_joints_to_settle():
    # moving until 3.0 s, still after: released SETTLED_FOR after 3.0 s
    speeds = [1.0 if 0.004 * (k + 1) <= 3.0 else 0.0 for k in range(2000)]
    _, at = _run(speeds)
    assert at == pytest.approx(3.0 + demo.SETTLED_FOR, abs=0.01)
    # still from the start: not before the demonstrated grasp has closed
    _, at = _run([0.0] * 2000)
    assert at == pytest.approx(demo.DEMO_CLOSED_S, abs=0.01)
    # never still: at the latest time
    _, at = _run([1.0] * 2000, latest=4.0)
    assert at == pytest.approx(4.0, abs=0.01)


def test_the_phase_ends_the_window_after_the_release_and_releases_once():
    watch, at = _run([0.0] * 1000)
    watch.released = watch.sim_time
    assert not watch.release_due(5.0)
    assert not watch.done(9.0)
    watch._joints(_joints(watch.sim_time + demo.RELEASE_WINDOW_S + 0.2, 0.0))
    assert watch.done(9.0)
