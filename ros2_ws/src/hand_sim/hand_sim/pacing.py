"""Real-time pacing: how many physics steps a tick owes so sim time holds wall time.

No middleware and no clock of its own: the node passes wall time in, so the policy is
tested with a scripted clock.

Sim time is anchored to wall time: at wall time w it should be
``sim0 + real_time_factor * (w - wall0)``. A tick steps what is due, so a short
scheduling stall (the process not run for a while) is caught up afterwards instead of
staying behind forever. Catching up is done in bounded bursts: a tick steps at most
``BURST_TICKS`` ticks' worth of sim time. The controller's last command is held during a
tick (commands are read between ticks), so the bound keeps that hold, and the jump in sim
time a subscriber sees between two callbacks, within two state periods (8 ms at the
default 250 Hz); and it still recovers a stall as fast as the stall happened (a 100 ms
stall is made up within the next 100 ms of wall time, given 2x headroom).
A lag beyond ``MAX_LAG_S`` is not a scheduling stall but an interruption (a debugger, a
suspended process, a machine that cannot keep up at all): the anchor is re-set there and
the time counted as dropped, since catching up seconds would replay them against a
stale command. The value follows MuJoCo's `simulate` viewer, which re-syncs once sim and
wall time are 0.1 s of sim time apart; ours is larger so that the longest stalls seen on a
loaded 2-core machine (about 0.2 s) are still caught up.
"""

from __future__ import annotations

import math

BURST_TICKS = 2  # a tick steps at most twice its nominal share of sim time
# Unpaced (factor 0: as fast as possible), a tick runs this many tick periods of sim time:
# each tick costs rclpy's executor a wait-set rebuild (0.3-0.5 ms, measured: more than a
# publish period's physics), so one period per tick halved the throughput; 25 leave it
# under 10 % while callbacks (commands, estop, services) still run every ~5 ms of wall
# time (100 ms of sim time).
UNPACED_TICKS = 25
MAX_LAG_S = 0.5  # wall seconds behind beyond which the lag is dropped, not caught up
BEHIND_WINDOWS = 2  # consecutive slow diagnostics windows that count as "cannot keep up"
SLOW_FRACTION = 0.9  # a window is slow below this fraction of the wanted factor


class RealTimePacer:
    """Steps due per tick for a sim stepping `timestep` s, ticking every `tick_period` s
    of wall time, at `real_time_factor` sim seconds per wall second (0: no pacing)."""

    def __init__(self, timestep: float, tick_period: float, real_time_factor: float) -> None:
        if timestep <= 0 or tick_period <= 0 or real_time_factor < 0:
            raise ValueError("timestep and tick_period must be > 0, real_time_factor >= 0")
        self.timestep = timestep
        self.tick_period = tick_period
        self.real_time_factor = real_time_factor
        self.dropped_s = 0.0  # sim time given up at re-anchors (interruptions)
        self.drops = 0
        self._wall0 = self._sim0 = 0.0

    @property
    def nominal_steps(self) -> int:
        """Steps a tick owes when on time (at least one); unpaced (factor 0),
        UNPACED_TICKS tick periods of sim time per tick."""
        factor = self.real_time_factor or UNPACED_TICKS
        return max(1, math.ceil(factor * self.tick_period / self.timestep - 1e-9))

    @property
    def max_steps(self) -> int:
        """The most steps one tick runs: the burst bound."""
        return BURST_TICKS * self.nominal_steps

    def anchor(self, wall: float, sim: float) -> None:
        """Sim time `sim` is on time at wall time `wall` (start, resume, reset, rate change)."""
        self._wall0, self._sim0 = wall, sim

    def lag(self, wall: float, sim: float) -> float:
        """Sim seconds that sim time is behind where it should be now (< 0: ahead)."""
        return self._sim0 + self.real_time_factor * (wall - self._wall0) - sim

    def steps_due(self, wall: float, sim: float) -> int:
        """Steps to run now, at most `max_steps`."""
        if self.real_time_factor == 0:
            return self.nominal_steps
        lag = self.lag(wall, sim)
        if lag > self.real_time_factor * MAX_LAG_S:
            # An interruption, not a stall: give the time up and start over from here,
            # after this tick's nominal share.
            dropped = lag - self.nominal_steps * self.timestep
            self.dropped_s += dropped
            self.drops += 1
            self.anchor(wall, sim + self.nominal_steps * self.timestep)
            return self.nominal_steps
        due = int(lag / self.timestep + 1e-9)
        return max(0, min(due, self.max_steps))


class KeepUpMonitor:
    """Whether sim time is sustainedly slower than wanted: the achieved factor over each
    diagnostics window, and "behind" only after BEHIND_WINDOWS slow windows in a row (a
    single stall makes one slow window, and the catch-up after it a fast one)."""

    def __init__(self) -> None:
        self.achieved = 0.0
        self.slow_windows = 0
        self._wall = self._sim = None

    def restart(self, wall: float, sim: float) -> None:
        """Start a window afresh (start, reset, pause, rate change): no factor across it."""
        self._wall, self._sim = wall, sim
        self.slow_windows = 0

    def window(self, wall: float, sim: float, wanted: float, running: bool) -> bool:
        """Close a window at (wall, sim); True when the sim cannot keep up."""
        if self._wall is None:
            self.restart(wall, sim)
            return False
        elapsed = wall - self._wall
        self.achieved = (sim - self._sim) / elapsed if elapsed > 0 else 0.0
        self._wall, self._sim = wall, sim
        slow = running and wanted > 0 and self.achieved < SLOW_FRACTION * wanted
        self.slow_windows = self.slow_windows + 1 if slow else 0
        return self.slow_windows >= BEHIND_WINDOWS
