"""One Euro filter and the occlusion-aware joint filter, against analytic signals."""

import numpy as np
import pytest

from hand_skill_capture.one_euro import OneEuroFilter
from hand_skill_capture.temporal import JointFilter

RATE = 30.0


def min_jerk(t: np.ndarray, t0: float, duration: float, amplitude: float) -> np.ndarray:
    s = np.clip((t - t0) / duration, 0, 1)
    return amplitude * (10 * s**3 - 15 * s**4 + 6 * s**5)


def test_one_euro_smooths_a_still_hand():
    rng = np.random.default_rng(1)
    t = np.arange(300) / RATE
    noisy = 0.5 + rng.normal(0, 0.03, t.size)
    f = OneEuroFilter()
    out = np.array([f(ti, np.array([x]))[0] for ti, x in zip(t, noisy)])
    assert np.std(out[60:]) < 0.35 * np.std(noisy[60:])


def test_one_euro_lags_a_fast_grasp_less_than_a_low_pass_of_equal_smoothing():
    """A 90 deg closure in 0.4 s (a fast grasp): the One Euro output stays close; a plain
    exponential low-pass at the filter's resting cutoff lags far behind."""
    t = np.arange(60) / RATE
    truth = min_jerk(t, 0.5, 0.4, np.pi / 2)
    f = OneEuroFilter(min_cutoff=1.5, beta=0.5)
    out = np.array([f(ti, np.array([x]))[0] for ti, x in zip(t, truth)])
    alpha = 1 / (1 + RATE / (2 * np.pi * 1.5))
    lp = np.zeros_like(truth)
    for i in range(1, t.size):
        lp[i] = alpha * truth[i] + (1 - alpha) * lp[i - 1]
    lag_euro = np.max(np.abs(out - truth))
    lag_lp = np.max(np.abs(lp - truth))
    assert np.rad2deg(lag_euro) < 15.0
    assert lag_euro < 0.5 * lag_lp


def test_one_euro_rejects_bad_parameters():
    with pytest.raises(ValueError):
        OneEuroFilter(min_cutoff=0.0)


def test_hidden_joint_is_predicted_with_falling_confidence_and_never_jumps():
    t = np.arange(90) / RATE
    truth = min_jerk(t, 0.5, 1.0, 1.2)  # the finger keeps closing while hidden
    hidden = (t >= 0.8) & (t < 0.8 + 10 / RATE)  # 10 frames
    f = JointFilter(1)
    out, conf = [], []
    for ti, x, h in zip(t, truth, hidden):
        a, c = f.update(ti, np.array([x]), np.array([0.0 if h else 1.0]))
        out.append(a[0])
        conf.append(c[0])
    out, conf = np.array(out), np.array(conf)
    i0 = np.flatnonzero(hidden)[0]
    assert np.all(np.diff(conf[i0:i0 + 10]) < 0)  # confidence falls while hidden
    assert conf[i0 + 9] < 0.2 and conf[-1] == 1.0
    assert np.rad2deg(np.max(np.abs(np.diff(out)))) < 10.0
    assert abs(out[-1] - truth[-1]) < np.deg2rad(2.0)  # caught up after the occlusion


def test_reacquired_far_measurement_is_walked_to():
    """Hidden 10 frames while the measurement moved 60 deg: no jump when it comes back."""
    f = JointFilter(1)
    for i in range(10):
        f.update(i / RATE, np.array([0.0]), np.array([1.0]))
    for i in range(10, 20):
        f.update(i / RATE, np.array([np.nan]), np.array([0.0]))
    prev = f.x[0]
    steps = []
    for i in range(20, 50):
        a, _ = f.update(i / RATE, np.array([np.deg2rad(60)]), np.array([1.0]))
        steps.append(a[0] - prev)
        prev = a[0]
    assert np.rad2deg(np.max(np.abs(steps))) < 10.0
    assert abs(prev - np.deg2rad(60)) < np.deg2rad(1.0)


def test_stale_stamp_holds():
    f = JointFilter(2)
    f.update(1.0, np.array([0.1, 0.2]), np.ones(2))
    a, _ = f.update(0.5, np.array([1.0, 1.0]), np.ones(2))
    np.testing.assert_allclose(a, [0.1, 0.2])
