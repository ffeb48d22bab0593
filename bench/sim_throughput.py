"""Simulation throughput on rclpy: sim_node against raw mujoco.mj_step on the same model.

1. raw: `mujoco.mj_step` in a loop on the node's own compiled model (measured before and
   after the node runs, in the same run: the machine's speed drifts);
2. node, as fast as possible (real_time_factor 0), publishing every topic at 250 Hz of
   sim time (/clock every step, /tf at 50 Hz), alone and with a subscriber process
   (rclpy, reliable, on /hand/joint_states): one taking the messages serialized, as the
   recorder does (the goal's case: what a reader costs the sim), then one taking Python
   messages (on 2 cores its deserializing, about a core's worth, competes with the sim);
3. node at real time, 1 kHz physics, publishing on: the achieved real-time factor, i.e.
   how far sim time lagged wall time over the window (stalls are caught up in bounded
   bursts, so a stall does not stay as lag).

Goals (issue: rclpy runtime): node/raw steps per second with a subscriber at least the old
dds backend's 0.40-0.44, then >= 0.5; real-time factor >= 1.0. The ratio is printed in
wall time (the issue's measure) and in CPU time of this process, which other processes
on a loaded machine disturb less. --profile FILE writes a cProfile (CPU time) of an
extra run with the subscriber.

    python bench/sim_throughput.py [--seconds 5] [--scene empty] [--profile FILE]
"""

from __future__ import annotations

import argparse
import cProfile
import os
import random
import signal
import subprocess
import sys
import time

# A domain of its own on loopback (the workspace's Fast DDS profile): never the network.
os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 99)))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
from hand_runtime.loopback import apply_loopback_default  # noqa: E402

apply_loopback_default()

import mujoco  # noqa: E402
import rclpy  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

from hand_sim.pacing import MAX_LAG_S  # noqa: E402
from hand_sim.sim_node import SimNode  # noqa: E402

OLD_DDS_RATIO = 0.40  # the old dds backend's ratio with a subscriber, issue 19 (0.40-0.44)
GOAL = 0.5

LISTENER = """
import signal
import sys
import rclpy
from rclpy.executors import ExternalShutdownException
from sensor_msgs.msg import JointState
# rclpy's handler stops the spin; Python's would raise KeyboardInterrupt inside a take
signal.signal(signal.SIGINT, lambda *_: None)
rclpy.init()
node = rclpy.create_node("sim_throughput_listener")
heard = []
node.create_subscription(JointState, "/hand/joint_states", heard.append, 10,
                         raw=sys.argv[1] == "raw")
try:
    rclpy.spin(node)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
print(len(heard))
"""


class Rate:
    """Steps per wall second and per CPU second of this process (all its threads: the
    DDS ones too). Other processes on a loaded machine take wall time, not CPU time, so
    the CPU ratio is the steadier of the two there."""

    def __init__(self, steps: int, wall: float, cpu: float) -> None:
        self.wall, self.cpu = steps / wall, steps / cpu


def raw_rate(model: mujoco.MjModel, seconds: float) -> Rate:
    data = mujoco.MjData(model)
    steps, t0, c0 = 0, time.perf_counter(), time.process_time()
    while time.perf_counter() - t0 < seconds:
        for _ in range(100):
            mujoco.mj_step(model, data)
        steps += 100
    return Rate(steps, time.perf_counter() - t0, time.process_time() - c0)


def node_run(seconds: float, params: list[str], wait_for_subscriber: bool = False,
             profile: cProfile.Profile | None = None) -> tuple[SimNode, Rate, float]:
    """Spin an in-process SimNode; (node, its steps' Rate, sim s per wall s)."""
    rclpy.init(args=["--ros-args", *[a for p in params for a in ("-p", p)]])
    node = SimNode()
    executor = SingleThreadedExecutor()  # as rclpy.spin(node) in run_node
    executor.add_node(node)
    try:
        pub = node.out.publishers["joints"]
        deadline = time.monotonic() + 30
        while wait_for_subscriber and pub.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                raise RuntimeError("the listener process never subscribed")
            executor.spin_once(timeout_sec=0.01)
        for _ in range(50):  # let matching settle
            executor.spin_once(timeout_sec=0.01)
        steps0, sim0, t0, c0 = node.steps, node.sim.time, time.perf_counter(), time.process_time()
        if profile is not None:
            profile.enable()
        while time.perf_counter() - t0 < seconds:
            executor.spin_once(timeout_sec=0.01)
        if profile is not None:
            profile.disable()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        return node, Rate(node.steps - steps0, wall, cpu), (node.sim.time - sim0) / wall
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown()


def listener(raw: bool) -> subprocess.Popen:
    """One real subscriber (reliable, depth 10) in its own process: taking serialized
    messages (raw, as the recorder does) or Python messages (as a Python node does)."""
    return subprocess.Popen([sys.executable, "-c", LISTENER, "raw" if raw else "messages"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)


def stop(proc: subprocess.Popen) -> str:
    """SIGINT the listener; what it printed (how many messages it heard)."""
    proc.send_signal(signal.SIGINT)
    try:
        return proc.communicate(timeout=20)[0].strip()
    except subprocess.TimeoutExpired:
        proc.kill()
        return "(killed: it did not stop on SIGINT) " + proc.communicate()[0].strip()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--scene", default="empty")
    parser.add_argument("--profile", help="write a cProfile of the run with a subscriber")
    args = parser.parse_args()
    common = [f"scene:={args.scene}", "publish_rate:=250.0", "clock_rate:=0.0",
              "tf_rate:=50.0"]
    fast = [*common, "real_time_factor:=0.0"]
    node, alone, _ = node_run(args.seconds, fast)
    raw_before = raw_rate(node.sim.model, args.seconds)
    sub = listener(raw=True)
    try:
        _, heard, _ = node_run(args.seconds, fast, wait_for_subscriber=True)
        paced, paced_rate, rtf = node_run(args.seconds, [*common, "real_time_factor:=1.0"],
                                          wait_for_subscriber=True)
        if args.profile:  # a run of its own: the profiler's cost stays out of the others
            profile = cProfile.Profile(time.thread_time)  # CPU: what other processes
            node_run(args.seconds, fast, wait_for_subscriber=True, profile=profile)
            profile.dump_stats(args.profile)
    finally:
        heard_raw = stop(sub)
    sub = listener(raw=False)
    try:
        _, heard_py, _ = node_run(args.seconds, fast, wait_for_subscriber=True)
    finally:
        heard_messages = stop(sub)
    raw_after = raw_rate(node.sim.model, args.seconds)
    raw_wall = (raw_before.wall + raw_after.wall) / 2
    raw_cpu = (raw_before.cpu + raw_after.cpu) / 2
    print(f"rclpy on {rclpy.get_rmw_implementation_identifier()}, loopback profile "
          f"{os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE')}")
    print(f"raw mj_step: {raw_wall:9.0f} steps/s (before {raw_before.wall:.0f}, after "
          f"{raw_after.wall:.0f}); {raw_cpu:.0f} steps per CPU s")
    print(f"listeners heard {heard_raw} joint states serialized, {heard_messages} as messages")
    for label, rate in (("no subscriber", alone), ("a subscriber process (raw)", heard),
                        ("a subscriber process taking messages", heard_py)):
        print(f"sim_node as fast as it can, publishing at 250 Hz of sim time (/clock every "
              f"step, /tf 50 Hz), {label}: {rate.wall:7.0f} steps/s, ratio node/raw "
              f"{rate.wall / raw_wall:.3f}; per CPU s {rate.cpu / raw_cpu:.3f}")
    ratio = heard.wall / raw_wall
    print(f"ratio node/raw with a subscriber (raw): {ratio:.3f} (old dds backend "
          f"{OLD_DDS_RATIO:.2f}: {'met' if ratio >= OLD_DDS_RATIO else 'NOT met'}; goal "
          f">= {GOAL}: {'met' if ratio >= GOAL else 'NOT met'}); in CPU time "
          f"{heard.cpu / raw_cpu:.3f}")
    # A real-time node is paced: it steps what is due at each 4 ms publish tick, so over
    # a window it can lag wall time by up to one tick without falling behind. The goal is
    # met when the lag is within that tick (rtf >= 1 - tick / window), not "about 1".
    tick = 1.0 / 250.0
    lag_ms = 1000 * (1.0 - rtf) * args.seconds
    met = rtf >= 1.0 - tick / args.seconds
    print(f"real-time factor at 1 kHz physics, publishing on, a subscriber: {rtf:.4f}; sim "
          f"time lagged wall time by {lag_ms:.1f} ms over {args.seconds:g} s (goal >= 1.0, "
          f"i.e. lag <= one {1000 * tick:.0f} ms tick: {'met' if met else 'NOT met'}); "
          f"headroom {heard.wall / 1000:.1f}x real time; CPU at real time "
          f"{100 * 1000 / paced_rate.cpu:.0f} % of one core")
    print(f"stalls over {1000 * MAX_LAG_S:.0f} ms given up rather than caught up: "
          f"{paced.pacer.drops} ({1000 * paced.pacer.dropped_s:.0f} ms); shorter ones are "
          f"caught up, at most {paced.pacer.max_steps} steps per tick")
    print(f"note: on {os.cpu_count()} cores the subscriber process competes with the node "
          "for CPU: one taking Python messages spends about a core deserializing them at "
          f"these rates; load average {os.getloadavg()[0]:.2f} at the end")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
