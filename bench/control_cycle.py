"""One full hand_control update (dynamics + 5 finger allocations + actuator mapping) timed
against the control period: 4 ms at 250 Hz and 1 ms at 1 kHz (issue goal: < 1 ms, i.e.
ratio < 1 at 1 kHz). Also the computed-torque vs PD tracking of a fast closing, both
measured in this run on the same in-process MuJoCo plant (hand_sim's HandSimulation).

    python bench/control_cycle.py [--cycles N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hand_control.controller import TendonController
from hand_description import load_hand


def timed_updates(ctl: TendonController, hand, cycles: int) -> np.ndarray:
    """Seconds per update along a moving closing motion (a new posture every update)."""
    lo, hi = hand.joint_limits.T
    rng = np.random.default_rng(0)
    q0 = np.clip(np.zeros(hand.n_joints), lo, hi)
    out = np.empty(cycles)
    for k in range(cycles):
        s = 0.5 - 0.5 * np.cos(2 * np.pi * k / 500)
        q = np.clip(q0 + s * 1.0, lo, hi)
        qd = rng.normal(0, 0.5, hand.n_joints)
        t = time.perf_counter()
        ctl.update(q, qd, np.clip(q + 0.05, lo, hi), np.full(hand.n_joints, 0.3),
                   np.full(hand.n_joints, 5.0), dt=0.004)
        out[k] = time.perf_counter() - t
    return out


def tracking(mode: str, duration: float) -> float:
    """RMS flexion error of a minimum-jerk closing over `duration` on the MuJoCo plant."""
    from hand_sim.simulation import HandSimulation

    hand = load_hand("pupin")
    sim = HandSimulation(hand, [], scene=True)
    ctl = TendonController(hand, mode=mode)
    names = hand.joint_names
    flex = [i for i, n in enumerate(names) if n.endswith(("_mcp", "_pip", "_dip"))]
    goal = np.zeros(hand.n_joints)
    for f in hand.finger_names:
        goal[[names.index(f"{f}_{j}") for j in ("mcp", "pip", "dip")]] = (1.2, 0.9, 0.3)
    errors, pending = [], None
    for k in range(int((duration + 0.3) / 0.004)):
        t = k * 0.004
        s = min(t / duration, 1.0)
        p = 10 * s**3 - 15 * s**4 + 6 * s**5
        v = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration if t < duration else 0.0
        a = (60 * s - 180 * s**2 + 120 * s**3) / duration**2 if t < duration else 0.0
        out = ctl.update(sim.joint_positions(), sim.joint_velocities(), goal * p, goal * v,
                         goal * a, dt=0.004)
        if pending is not None:  # one period of transport delay, as over DDS
            sim.set_targets(np.arange(len(hand.servo_names)), pending)
        pending = out.servo_positions
        sim.step(4)
        if t <= duration:
            s1 = min((t + 0.004) / duration, 1.0)
            want = goal * (10 * s1**3 - 15 * s1**4 + 6 * s1**5)
            errors.append((want - sim.joint_positions())[flex])
    return float(np.sqrt(np.mean(np.square(errors))))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cycles", type=int, default=2000, help="updates to time")
    args = parser.parse_args()
    hand = load_hand("pupin")
    for mode in ("computed_torque", "pd"):
        ctl = TendonController(hand, mode=mode)
        timed_updates(ctl, hand, 50)  # warm up
        t = timed_updates(ctl, hand, args.cycles)
        med, p99 = np.median(t), np.percentile(t, 99)
        print(f"{mode:16s} update: median {1e6 * med:7.1f} us, p99 {1e6 * p99:7.1f} us, "
              f"max {1e6 * t.max():7.1f} us (sliding wrap angles evaluated every update)")
        print(f"{'':16s} ratio to 4 ms (250 Hz): {med / 4e-3:.3f} (p99 {p99 / 4e-3:.3f}); "
              f"to 1 ms (1 kHz): {med / 1e-3:.3f} (p99 {p99 / 1e-3:.3f}); goal < 1")
    for duration in (1.0, 0.6):
        ct, pd = tracking("computed_torque", duration), tracking("pd", duration)
        print(f"closing of all fingers in {duration:g} s: RMS error computed torque "
              f"{ct:.4f} rad, PD + gravity {pd:.4f} rad, ratio CT/PD {ct / pd:.2f} "
              "(< 1: computed torque better)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
