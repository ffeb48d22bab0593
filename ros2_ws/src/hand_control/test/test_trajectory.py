"""JointTrajectory following: time_from_start honoured, limits on single points,
pre-emption without jumps, unnamed joints keep theirs, bad input refused."""

import numpy as np
import pytest

from hand_control.trajectory import TrajectoryFollower, TrajectoryPoint, TrajectoryRejected

NAMES = ["a", "b", "c"]
LO, HI = np.array([0.0, -1.0, -2.0]), np.array([1.5, 1.0, 2.0])


def follower(vmax=2.0, amax=20.0):
    f = TrajectoryFollower(NAMES, LO, HI, vmax, amax, 0.3)
    f.hold(np.zeros(3), 0.0)
    return f


def sample_path(f, t0, t1, n=2001):
    ts = np.linspace(t0, t1, n)
    refs = [f.sample(t) for t in ts]
    return ts, np.array([r.position for r in refs]), np.array([r.velocity for r in refs]), \
        np.array([r.acceleration for r in refs])


def test_points_reached_at_their_time_from_start():
    f = follower(vmax=100, amax=1e4)
    f.set(0.0, None, ["a", "b"], [TrajectoryPoint(0.5, [0.5, 0.2]),
                                  TrajectoryPoint(1.0, [1.0, -0.3])])
    np.testing.assert_allclose(f.sample(0.5).position[:2], [0.5, 0.2], atol=1e-12)
    np.testing.assert_allclose(f.sample(1.0).position[:2], [1.0, -0.3], atol=1e-12)
    np.testing.assert_allclose(f.sample(5.0).position[:2], [1.0, -0.3])


def test_header_stamp_delays_the_start():
    f = follower(vmax=100, amax=1e4)
    f.set(1.0, 3.0, ["a"], [TrajectoryPoint(0.0, [0.0]), TrajectoryPoint(1.0, [1.0])])
    assert f.sample(2.9).position[0] == pytest.approx(0.0)
    assert f.sample(4.0).position[0] == pytest.approx(1.0)


def test_single_point_is_approached_within_velocity_and_acceleration_limits():
    f = follower(vmax=2.0, amax=20.0)
    f.set(0.0, None, ["a", "b", "c"], [TrajectoryPoint(0.0, [1.4, -0.9, 1.9])])
    ts, p, v, a = sample_path(f, 0.0, 3.0)
    assert np.max(np.abs(v)) <= 2.0 * 1.002
    assert np.max(np.abs(a)) <= 20.0 * 1.002
    # and independently: finite differences of the sampled positions respect them too
    assert np.max(np.abs(np.diff(p, axis=0) / np.diff(ts)[:, None])) <= 2.0 * 1.01
    np.testing.assert_allclose(p[-1], [1.4, -0.9, 1.9], atol=1e-9)


def test_pre_emption_is_continuous_and_unnamed_joints_keep_their_targets():
    f = follower()
    f.set(0.0, None, ["a", "b"], [TrajectoryPoint(2.0, [1.0, 0.8])])
    before = f.sample(1.0)
    f.set(1.0, None, ["a"], [TrajectoryPoint(1.0, [0.0])])  # a turns back, b carries on
    after = f.sample(1.0)
    np.testing.assert_allclose(after.position, before.position, atol=1e-12)
    np.testing.assert_allclose(after.velocity, before.velocity, atol=1e-12)
    end = f.sample(10.0).position
    assert end[0] == pytest.approx(0.0) and end[1] == pytest.approx(0.8)


def test_targets_clamped_to_joint_limits_and_efforts_bounded():
    f = follower(vmax=100, amax=1e4)
    f.set(0.0, None, NAMES, [TrajectoryPoint(0.1, [9.0, -9.0, 0.0], effort=[5.0, -5.0, 0.1])])
    ref = f.sample(1.0)
    np.testing.assert_allclose(ref.position, [1.5, -1.0, 0.0])
    np.testing.assert_allclose(ref.effort, [0.3, -0.3, 0.1])
    assert f.clamped == ("a", "b")
    _, p, _, _ = sample_path(f, 0.0, 1.0)
    assert np.all(p >= LO) and np.all(p <= HI)


@pytest.mark.parametrize("names,points", [
    ([], [TrajectoryPoint(1.0, [])]),
    (["a"], []),
    (["zz"], [TrajectoryPoint(1.0, [0.0])]),
    (["a", "a"], [TrajectoryPoint(1.0, [0.0, 0.0])]),
    (["a", "b"], [TrajectoryPoint(1.0, [0.0])]),
    (["a"], [TrajectoryPoint(1.0, [np.nan])]),
    (["a"], [TrajectoryPoint(1.0, [0.1], velocities=[np.inf])]),
    (["a"], [TrajectoryPoint(1.0, [0.1], effort=[1.0, 2.0])]),
    (["a"], [TrajectoryPoint(1.0, [0.1]), TrajectoryPoint(1.0, [0.2])]),
    (["a"], [TrajectoryPoint(-1.0, [0.1])]),
])
def test_bad_trajectories_are_refused_and_change_nothing(names, points):
    f = follower()
    f.set(0.0, None, ["a"], [TrajectoryPoint(1.0, [0.7])])
    with pytest.raises(TrajectoryRejected):
        f.set(0.5, None, names, points)
    assert f.sample(2.0).position[0] == pytest.approx(0.7)
