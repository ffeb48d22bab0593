"""JointState(23) round trip between two processes: our runtime (rclpy from the PyPI
wheels on Fast DDS, with the workspace's loopback profile: UDP on 127.0.0.1 plus shared
memory) against the real ROS 2 Jazzy peer (its own rclpy on Cyclone DDS, run from its own
environment), in the same run on the same machine.

This process sends a 23-joint sensor_msgs/JointState, an echo process of the same kind
sends it back; p50 and p99 of the round trip and the largest publish rate are printed, with
the ratios wheels/peer and against the limit of issue 19 (the round trip p99 of the deleted
home-made DDS backend, 0.9-1.1 ms measured then: 1.1 ms is the limit). The peer is measured
when HAND_ROS2_JAZZY names a folder with activate.sh and HAND_ROS2_JAZZY_VENV its venv (as
`make bench` sets them); otherwise it is reported as skipped.

    python bench/runtime_latency.py [--trips 2000] [--rate-seconds 3]
"""

import argparse
import json
import os
import random
import statistics
import subprocess
import sys
import time

N_JOINTS = 23
DDS_BACKEND_P99_US = 1100.0  # issue 19: the dds backend's round trip p99, the limit
HERE = os.path.dirname(os.path.abspath(__file__))


class Endpoint:
    """One rclpy node with a publisher and a subscription; the same code on either side."""

    def __init__(self, send_topic: str, recv_topic: str) -> None:
        import rclpy
        from rclpy.node import Node
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        self.rclpy = rclpy
        rclpy.init()
        self.node = Node(f"bench_{os.getpid()}")
        self.JointState = JointState
        self.inbox: list = []
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.node.create_publisher(JointState, send_topic, qos)
        self.node.create_subscription(JointState, recv_topic, self.inbox.append, qos)

    def sample(self):
        return self.JointState(name=[f"joint_{i}" for i in range(N_JOINTS)],
                               position=[0.1] * N_JOINTS, velocity=[0.0] * N_JOINTS,
                               effort=[0.0] * N_JOINTS)

    def send(self, msg) -> None:
        self.pub.publish(msg)

    def receive(self, timeout_s: float) -> list:
        self.rclpy.spin_once(self.node, timeout_sec=timeout_s)
        got, self.inbox[:] = list(self.inbox), []
        return got


def echo(seconds: float) -> None:
    ep = Endpoint("/bench/pong", "/bench/ping")
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        for msg in ep.receive(0.1):
            if msg.header.frame_id != "count":  # the rate test only sends
                ep.send(msg)


def measure(trips: int, rate_seconds: float) -> dict:
    """Round trips against an echo child of this same interpreter and environment."""
    child = subprocess.Popen([sys.executable, __file__, "--role", "echo",
                              "--seconds", str(60 + trips / 200 + rate_seconds)],
                             stdout=subprocess.DEVNULL)
    try:
        ep = Endpoint("/bench/ping", "/bench/pong")
        msg = ep.sample()
        _warm_up(ep, msg)
        rtts = []
        for _ in range(trips):
            t0 = time.perf_counter()
            ep.send(msg)
            while not ep.receive(1.0):
                pass
            rtts.append(time.perf_counter() - t0)
        rate = _send_rate(ep, msg, rate_seconds)
    finally:
        child.terminate()
        child.wait(timeout=10)
    rtts.sort()
    return {"p50_us": 1e6 * statistics.median(rtts),
            "p99_us": 1e6 * rtts[min(len(rtts) - 1, int(0.99 * len(rtts)))],
            "rate_hz": rate}


def _warm_up(ep, msg) -> None:
    deadline = time.monotonic() + 30  # discovery on loopback can take a few seconds
    while time.monotonic() < deadline:
        ep.send(msg)
        if ep.receive(0.1):
            end = time.monotonic() + 1.0  # drain the echoes of the repeated sends
            while time.monotonic() < end:
                ep.receive(0.01)
            return
    raise RuntimeError("the echo process never answered: DDS discovery failed")


def _send_rate(ep, msg, seconds: float) -> float:
    """Messages per second one publisher puts out (the echo only receives them)."""
    msg.header.frame_id = "count"
    sent, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        ep.send(msg)
        sent += 1
    return sent / (time.perf_counter() - t0)


def measure_peer(trips: int, rate_seconds: float) -> dict | str:
    """The Jazzy peer's numbers, from a child in the peer's own environment (its python,
    rclpy and Cyclone DDS); the reason as a string when that is not possible."""
    sys.path.insert(0, os.path.join(HERE, "..", "ros2_ws", "src", "hand_runtime"))
    from hand_runtime.testing import ros2_environment

    env, why = ros2_environment()
    if env is None:
        return why
    done = subprocess.run(["python", __file__, "--role", "measure-one", "--trips", str(trips),
                           "--rate-seconds", str(rate_seconds)], env=env, capture_output=True,
                          text=True, timeout=900)
    if done.returncode != 0:
        return f"the peer's run failed: {done.stderr[-500:]}"
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trips", type=int, default=2000)
    parser.add_argument("--rate-seconds", type=float, default=3.0)
    parser.add_argument("--role", choices=["measure", "measure-one", "echo"],
                        default="measure")
    parser.add_argument("--seconds", type=float, default=60.0)
    args = parser.parse_args()
    if args.role == "echo":
        try:
            echo(args.seconds)
        except Exception:  # noqa: BLE001 - SIGTERM from the measuring process: done
            pass
        return 0
    if args.role == "measure-one":
        print(json.dumps(measure(args.trips, args.rate_seconds)))
        return 0
    # A domain of its own, on loopback (network rule): the peer child gets the same id.
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 99)))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    sys.path.insert(0, os.path.join(HERE, "..", "ros2_ws", "src", "hand_runtime"))
    from hand_runtime.loopback import apply_loopback_default

    os.environ.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
    apply_loopback_default()
    print(f"measuring rclpy wheels (Fast DDS, loopback + shared memory): {args.trips} round "
          "trips ...", flush=True)
    results = {"wheels": measure(args.trips, args.rate_seconds)}
    print(f"measuring the Jazzy peer (rclpy on Cyclone DDS): {args.trips} round trips ...",
          flush=True)
    peer = measure_peer(args.trips, args.rate_seconds)
    if isinstance(peer, str):
        print(f"    peer: skipped ({peer})")
    else:
        results["peer"] = peer
    for kind, r in results.items():
        print(f"{kind:>8}: round trip p50 {r['p50_us']:7.0f} us  p99 {r['p99_us']:7.0f} us  "
              f"max publish rate {r['rate_hz']:8.0f} msg/s")
    ours = results["wheels"]
    ratio = ours["p99_us"] / DDS_BACKEND_P99_US
    print(f"ratio wheels p99 / dds backend p99 ({DDS_BACKEND_P99_US:.0f} us, issue 19): "
          f"{ratio:.2f} (goal <= 1.00: {'met' if ratio <= 1.0 else 'NOT met'})")
    if "peer" in results:
        for key, what in (("p50_us", "p50"), ("p99_us", "p99"), ("rate_hz", "rate")):
            print(f"ratio wheels/peer {what}: {ours[key] / results['peer'][key]:.2f}"
                  + (" (below 1: faster than the peer)" if key != "rate_hz" else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
