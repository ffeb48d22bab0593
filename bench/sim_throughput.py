"""Simulation throughput: sim_node against raw mujoco.mj_step on the same model.

1. raw: `mujoco.mj_step` in a loop on the node's own compiled model;
2. node, as fast as possible (real_time_factor 0), publishing every topic at 250 Hz of
   sim time (clock every step), alone and with a subscriber process listening;
3. node at real time, 1 kHz physics, publishing on: the achieved real-time factor, i.e.
   how far sim time lagged wall time over the window (stalls are caught up in bounded
   bursts, so a stall does not stay as lag).

Goals (issue: hand_sim): node/raw steps per second >= 0.5; real-time factor >= 1.0.

    python bench/sim_throughput.py [--seconds 5] [--scene empty]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

import mujoco  # noqa: E402

import hand_runtime as rt  # noqa: E402
from hand_sim.pacing import MAX_LAG_S  # noqa: E402
from hand_sim.sim_node import SimNode  # noqa: E402


def raw_rate(model: mujoco.MjModel, seconds: float) -> float:
    data = mujoco.MjData(model)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(100):
            mujoco.mj_step(model, data)
        steps += 100
    return steps / (time.perf_counter() - t0)


def node_run(seconds: float, params: list[str]) -> tuple[SimNode, float, float]:
    """Spin an in-process SimNode; (node, steps per wall second, sim s per wall s)."""
    rt.init(args=["--ros-args", *[a for p in params for a in ("-p", p)]])
    node = SimNode()
    try:
        for _ in range(50):  # let discovery with the listener settle
            rt.spin_once(node, timeout_sec=0.01)
        steps0, sim0, t0 = node.steps, node.sim.time, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            rt.spin_once(node, timeout_sec=0.01)
        wall = time.perf_counter() - t0
        return node, (node.steps - steps0) / wall, (node.sim.time - sim0) / wall
    finally:
        node.destroy_node()
        rt.shutdown()


def listener(seconds: float) -> subprocess.Popen:
    """`hand topic hz` on /hand/joint_states in its own process: one real subscriber."""
    return subprocess.Popen([sys.executable, "-m", "hand_bringup", "topic", "hz",
                             "/hand/joint_states", "--duration", str(seconds)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--scene", default="empty")
    args = parser.parse_args()
    common = [f"scene:={args.scene}", "publish_rate:=250.0", "clock_rate:=0.0"]
    fast = [*common, "real_time_factor:=0.0"]
    node, alone, _ = node_run(args.seconds, fast)
    raw = raw_rate(node.sim.model, args.seconds)
    sub = listener(2 * args.seconds + 30)
    try:
        _, heard, _ = node_run(args.seconds, fast)
        paced, _, rtf = node_run(args.seconds, [*common, "real_time_factor:=1.0"])
    finally:
        sub.terminate()
        sub.wait(timeout=10)
    raw = (raw + raw_rate(node.sim.model, args.seconds)) / 2  # before and after: drift
    print(f"raw mj_step:                 {raw:9.0f} steps/s")
    for label, rate in (("no subscriber", alone), ("a subscriber process", heard)):
        ratio = rate / raw
        print(f"sim_node as fast as it can, publishing at 250 Hz of sim time (/clock every "
              f"step), {label}: {rate:7.0f} steps/s, ratio node/raw {ratio:.3f} "
              f"(goal >= 0.50: {'met' if ratio >= 0.5 else 'NOT met'})")
    # A real-time node is paced: it steps what is due at each 4 ms publish tick, so over
    # a window it can lag wall time by up to one tick without falling behind. The goal is
    # met when the lag is within that tick (rtf >= 1 - tick / window), not "about 1".
    tick = 1.0 / 250.0
    lag_ms = 1000 * (1.0 - rtf) * args.seconds
    met = rtf >= 1.0 - tick / args.seconds
    print(f"real-time factor at 1 kHz physics, publishing on, a subscriber: {rtf:.4f}; sim "
          f"time lagged wall time by {lag_ms:.1f} ms over {args.seconds:g} s (goal >= 1.0, "
          f"i.e. lag <= one {1000 * tick:.0f} ms tick: {'met' if met else 'NOT met'}); "
          f"headroom {heard / 1000:.1f}x real time")
    print(f"stalls over {1000 * MAX_LAG_S:.0f} ms given up rather than caught up: {paced.pacer.drops} "
          f"({1000 * paced.pacer.dropped_s:.0f} ms); shorter ones are caught up, at most "
          f"{paced.pacer.max_steps} steps per tick")
    print("note: on 2 cores the subscriber process competes with the node for CPU")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
