"""JointState round-trip latency and message rate: hand_runtime vs raw Cyclone DDS and
vs real rclpy (ROS 2 Jazzy, rmw_cyclonedds_cpp).

Two processes each way, on loopback (the default LOCALHOST Cyclone config): this process
sends a 23-joint JointState, an echo process of the same kind sends it back. All kinds are
measured in the same run on the same machine; the goal (issue: foundation) is that
hand_runtime adds under 50% to raw Cyclone's p50 round trip. rclpy is measured when it
imports here or when HAND_ROS2_JAZZY names a folder with an activate.sh (as `make bench`
sets it); otherwise it is reported as skipped.

    python bench/runtime_latency.py [--trips 2000] [--rate-seconds 3]
"""


import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, field

os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

import numpy as np  # noqa: E402

N_JOINTS = 23


# ---- raw Cyclone side: hand-written IdlStructs with ROS 2 names ------------------------
# Module level: Cyclone resolves the (string) annotations from this module's globals.
from cyclonedds.idl import IdlStruct, types  # noqa: E402


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: types.int32 = 0
    nanosec: types.uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class RawJointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header = field(default_factory=Header)
    name: types.sequence[str] = field(default_factory=list)
    position: types.sequence[types.float64] = field(default_factory=list)
    velocity: types.sequence[types.float64] = field(default_factory=list)
    effort: types.sequence[types.float64] = field(default_factory=list)


class RawEndpoint:
    def __init__(self, send_topic: str, recv_topic: str) -> None:
        from cyclonedds.core import ReadCondition, SampleState, ViewState, InstanceState, WaitSet
        from cyclonedds.domain import Domain, DomainParticipant
        from cyclonedds.pub import DataWriter
        from cyclonedds.qos import Policy, Qos
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic
        from cyclonedds.util import duration

        from hand_runtime.dds.config import cyclone_config, domain_id

        self.JointState = RawJointState
        self.domain = Domain(domain_id(), cyclone_config())
        dp = DomainParticipant(domain_id())
        qos = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)),
                  Policy.History.KeepLast(10))
        self.writer = DataWriter(dp, Topic(dp, send_topic, self.JointState), qos=qos)
        self.reader = DataReader(dp, Topic(dp, recv_topic, self.JointState), qos=qos)
        self.waitset = WaitSet(dp)
        self.waitset.attach(ReadCondition(self.reader, SampleState.Any | ViewState.Any
                                          | InstanceState.Any))

    def sample(self):
        return self.JointState(name=[f"joint_{i}" for i in range(N_JOINTS)],
                               position=[0.1] * N_JOINTS, velocity=[0.0] * N_JOINTS,
                               effort=[0.0] * N_JOINTS)

    def send(self, msg) -> None:
        self.writer.write(msg)

    def receive(self, timeout_s: float) -> list:
        self.waitset.wait(int(timeout_s * 1e9))
        return self.reader.take(N=100)


class RuntimeEndpoint:
    def __init__(self, send_topic: str, recv_topic: str) -> None:
        import hand_runtime as rt

        self.rt = rt
        rt.init(args=[])
        self.node = rt.Node(f"bench_{os.getpid()}")
        self.JointState = rt.msg_type("sensor_msgs/msg/JointState")
        self.inbox: list = []
        self.pub = self.node.create_publisher(self.JointState, send_topic, 10)
        self.node.create_subscription(self.JointState, recv_topic, self.inbox.append, 10)

    def sample(self):
        return self.JointState(name=[f"joint_{i}" for i in range(N_JOINTS)],
                               position=np.full(N_JOINTS, 0.1), velocity=np.zeros(N_JOINTS),
                               effort=np.zeros(N_JOINTS))

    def send(self, msg) -> None:
        self.pub.publish(msg)

    def receive(self, timeout_s: float) -> list:
        self.rt.spin_once(self.node, timeout_sec=timeout_s)
        got, self.inbox[:] = list(self.inbox), []
        return got


class RclpyEndpoint(RuntimeEndpoint):
    """Real rclpy: the same node code path a ROS 2 user has (rclpy's JointState)."""

    def __init__(self, send_topic: str, recv_topic: str) -> None:
        import rclpy
        from rclpy.node import Node
        from sensor_msgs.msg import JointState

        self.rclpy = rclpy
        rclpy.init()
        self.node = Node(f"bench_rclpy_{os.getpid()}")
        self.JointState = JointState
        self.inbox = []
        self.pub = self.node.create_publisher(JointState, send_topic, 10)
        self.node.create_subscription(JointState, recv_topic, self.inbox.append, 10)

    def sample(self):
        return self.JointState(name=[f"joint_{i}" for i in range(N_JOINTS)],
                               position=[0.1] * N_JOINTS, velocity=[0.0] * N_JOINTS,
                               effort=[0.0] * N_JOINTS)

    def receive(self, timeout_s: float) -> list:
        self.rclpy.spin_once(self.node, timeout_sec=timeout_s)
        got, self.inbox[:] = list(self.inbox), []
        return got


def make(kind: str, send: str, recv: str):
    prefix = "rt" if kind == "raw" else ""  # raw Cyclone spells the ROS mangling itself
    cls = {"raw": RawEndpoint, "runtime": RuntimeEndpoint, "rclpy": RclpyEndpoint}[kind]
    return cls(prefix + send, prefix + recv)


def measure_rclpy(trips: int, rate_seconds: float) -> dict | str:
    """rclpy's numbers, measured here if it imports, else in a child with Jazzy sourced;
    the reason as a string when neither is possible."""
    import importlib.util

    if importlib.util.find_spec("rclpy") is not None:
        return measure("rclpy", trips, rate_seconds)
    from hand_runtime.testing import ros2_environment

    env, why = ros2_environment()
    if env is None:
        return why
    done = subprocess.run([sys.executable, __file__, "--role", "measure-one", "--kind", "rclpy",
                           "--trips", str(trips), "--rate-seconds", str(rate_seconds)],
                          env=env, capture_output=True, text=True, timeout=600)
    if done.returncode != 0:
        return f"rclpy run failed: {done.stderr[-500:]}"
    return json.loads(done.stdout.strip().splitlines()[-1])


# ---- the two roles --------------------------------------------------------------------
def echo(kind: str, seconds: float) -> None:
    ep = make(kind, "/bench/pong", "/bench/ping")
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        for msg in ep.receive(0.1):
            if msg.header.frame_id == "count":
                continue  # rate test: receive only
            ep.send(msg)
    print("echo done", flush=True)


def measure(kind: str, trips: int, rate_seconds: float) -> dict:
    child = subprocess.Popen([sys.executable, __file__, "--role", "echo", "--kind", kind,
                              "--seconds", str(30 + trips / 300 + rate_seconds)],
                             stdout=subprocess.DEVNULL)
    try:
        ep = make(kind, "/bench/ping", "/bench/pong")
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
    return {"p50_us": 1e6 * statistics.median(rtts),
            "p99_us": 1e6 * float(np.percentile(rtts, 99)), "rate_hz": rate}


def _warm_up(ep, msg) -> None:
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        ep.send(msg)
        if ep.receive(0.1):
            for _ in range(50):  # drain duplicates from the repeated warm-up sends
                ep.receive(0.01)
            return
    raise RuntimeError("echo process never answered: DDS discovery failed")


def _send_rate(ep, msg, seconds: float) -> float:
    """Messages per second one publisher can put out (the echo only receives them)."""
    msg.header.frame_id = "count"
    sent, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        ep.send(msg)
        sent += 1
    return sent / (time.perf_counter() - t0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trips", type=int, default=2000)
    parser.add_argument("--rate-seconds", type=float, default=3.0)
    parser.add_argument("--role", choices=["measure", "measure-one", "echo"],
                        default="measure")
    parser.add_argument("--kind", choices=["raw", "runtime", "rclpy"], default="raw")
    parser.add_argument("--seconds", type=float, default=60.0)
    args = parser.parse_args()
    if args.role == "echo":
        try:
            echo(args.kind, args.seconds)
        except KeyboardInterrupt:  # SIGTERM from the measuring process: done
            pass
        return 0
    if args.role == "measure-one":
        print(json.dumps(measure(args.kind, args.trips, args.rate_seconds)))
        return 0
    results = {}
    for kind in ("raw", "runtime"):
        print(f"measuring {kind}: {args.trips} round trips ...", flush=True)
        results[kind] = measure(kind, args.trips, args.rate_seconds)
    print(f"measuring rclpy: {args.trips} round trips ...", flush=True)
    rclpy_result = measure_rclpy(args.trips, args.rate_seconds)
    if isinstance(rclpy_result, str):
        print(f"   rclpy: skipped ({rclpy_result})")
    else:
        results["rclpy"] = rclpy_result
    raw, ours = results["raw"], results["runtime"]
    for kind, r in results.items():
        print(f"{kind:>8}: round trip p50 {r['p50_us']:7.0f} us  p99 {r['p99_us']:7.0f} us  "
              f"max publish rate {r['rate_hz']:8.0f} msg/s")
    ratio = ours["p50_us"] / raw["p50_us"]
    print(f"ratio runtime/raw p50: {ratio:.2f} (goal < 1.50: {'met' if ratio < 1.5 else 'NOT met'})")
    print(f"ratio runtime/raw p99: {ours['p99_us'] / raw['p99_us']:.2f}")
    print(f"ratio runtime/raw rate: {ours['rate_hz'] / raw['rate_hz']:.2f}")
    if "rclpy" in results:
        real = results["rclpy"]
        print(f"ratio runtime/rclpy p50: {ours['p50_us'] / real['p50_us']:.2f} "
              f"(below 1: faster than real rclpy)")
        print(f"ratio runtime/rclpy p99: {ours['p99_us'] / real['p99_us']:.2f}")
        print(f"ratio runtime/rclpy rate: {ours['rate_hz'] / real['rate_hz']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
