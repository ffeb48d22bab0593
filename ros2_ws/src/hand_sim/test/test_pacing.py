"""The real-time pacing policy against a scripted wall clock: an ideal stepper that runs
whatever is due, ticks every 4 ms, and is sometimes not run at all (a stall)."""

import pytest

from hand_sim.pacing import (
    BURST_TICKS, MAX_LAG_S, UNPACED_TICKS, KeepUpMonitor, RealTimePacer,
)

DT, TICK = 0.001, 0.004


def run(pacer, stalls, seconds, start=0.0):
    """Tick at TICK; `stalls` maps a tick index to extra wall seconds lost before it.
    Returns (sim time, final wall time, the steps of each tick)."""
    wall, sim, steps = start, 0.0, []
    pacer.anchor(wall, sim)
    for i in range(int(seconds / TICK)):
        wall += TICK + stalls.get(i, 0.0)
        n = pacer.steps_due(wall, sim)
        steps.append(n)
        sim += n * DT
    return sim, wall, steps


def test_on_time_it_steps_one_tick_of_sim_time_per_tick():
    sim, wall, steps = run(RealTimePacer(DT, TICK, 1.0), {}, 2.0)
    assert set(steps) == {4}
    assert sim == pytest.approx(wall, abs=DT)


@pytest.mark.parametrize("stall", [0.05, 0.2, 0.45])
def test_a_stall_is_caught_up_in_bounded_bursts_and_leaves_no_lag(stall):
    pacer = RealTimePacer(DT, TICK, 1.0)
    sim, wall, steps = run(pacer, {100: stall, 400: stall}, 5.0)
    assert wall - sim < DT + 1e-9  # no lag left: sim time is back on wall time
    assert max(steps) == BURST_TICKS * 4  # the controller never sees a bigger jump
    assert pacer.drops == 0


def test_an_interruption_beyond_max_lag_is_dropped_not_replayed():
    pacer = RealTimePacer(DT, TICK, 1.0)
    sim, wall, steps = run(pacer, {100: 3.0}, 2.0)
    assert pacer.drops == 1 and pacer.dropped_s == pytest.approx(3.0, abs=0.01)
    assert max(steps) <= BURST_TICKS * 4
    assert wall - pacer.dropped_s - sim == pytest.approx(0.0, abs=DT)


def test_the_factor_scales_the_share_and_the_bound():
    pacer = RealTimePacer(DT, TICK, 2.0)
    sim, wall, steps = run(pacer, {50: 0.1}, 3.0)
    assert max(steps) == BURST_TICKS * 8
    assert sim == pytest.approx(2.0 * wall, abs=2 * DT)


def test_unpaced_steps_a_batch_of_tick_periods_per_tick():
    """Unpaced (factor 0), each tick runs UNPACED_TICKS tick periods, whatever the wall time."""
    pacer = RealTimePacer(DT, TICK, 0.0)
    assert pacer.steps_due(100.0, 0.0) == UNPACED_TICKS * 4
    assert pacer.steps_due(0.0, 1000.0) == UNPACED_TICKS * 4


def test_a_machine_that_cannot_keep_up_is_bounded_per_tick_and_reported():
    # only 2 steps of 4 can run per tick: lag grows until dropped, again and again
    pacer, monitor = RealTimePacer(DT, TICK, 1.0), KeepUpMonitor()
    wall = sim = 0.0
    pacer.anchor(wall, sim)
    monitor.restart(wall, sim)
    reports = []
    for i in range(1, 1001):
        wall += TICK
        sim += min(2, pacer.steps_due(wall, sim)) * DT
        if i % 250 == 0:  # 1 s diagnostics windows
            reports.append(monitor.window(wall, sim, 1.0, True))
    assert reports == [False, True, True, True]
    assert monitor.achieved == pytest.approx(0.5, abs=0.01)
    assert pacer.drops >= 1 and MAX_LAG_S <= pacer.dropped_s


def test_one_stall_is_never_reported_as_cannot_keep_up():
    pacer, monitor = RealTimePacer(DT, TICK, 1.0), KeepUpMonitor()
    wall = sim = 0.0
    pacer.anchor(wall, sim)
    monitor.restart(wall, sim)
    reports = []
    for i in range(1, 1251):
        wall += TICK + (0.3 if i == 240 else 0.0)  # a stall just before a window ends
        sim += pacer.steps_due(wall, sim) * DT
        if i % 250 == 0:
            reports.append(monitor.window(wall, sim, 1.0, True))
    assert not any(reports)
    assert monitor.slow_windows == 0
