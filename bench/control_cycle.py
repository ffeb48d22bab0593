"""One full hand_control update (dynamics + 5 finger allocations + actuator mapping) timed
against the control period: 4 ms at 250 Hz and 1 ms at 1 kHz (issue goal: < 1 ms, i.e.
ratio < 1 at 1 kHz). Also the computed-torque vs PD tracking of a fast closing, both
measured in this run on the same in-process MuJoCo plant (hand_sim's HandSimulation).
Then the node over rclpy (issue 19 goal: it handles every joint state at 250 Hz on a
quiet machine): controller_node in its own process, fed 250 Hz joint states (plus the
tendon_forces and actuator_states it also subscribes, at the same rate, as hand_sim
sends them) from this one on loopback; the ratio of joint states it used (its
/diagnostics counter) and of commands it sent to joint states published, goal 1.

    python bench/control_cycle.py [--cycles N] [--node-seconds S] [--skip-node]
"""

from __future__ import annotations

import argparse
import bisect
import os
import random
import sys
import threading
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


class _Feeder:
    """Publishes the sim's three state topics at `rate` from a thread of its own, on
    absolute deadlines (so a slow spin of the receiving side does not slow it)."""

    def __init__(self, node, hand, rate: float) -> None:
        from sensor_msgs.msg import JointState

        from hand_runtime.fixed_layout_encoders import JointStateEncoder

        self.topics = [(node.create_publisher(JointState, f"/hand/{topic}", 10),
                        JointStateEncoder(names), len(names))
                       for topic, names in (("joint_states", hand.joint_names),
                                            ("tendon_forces", hand.tendon_names),
                                            ("actuator_states", hand.servo_names))]
        self.q = np.clip(np.full(hand.n_joints, 0.3), *hand.joint_limits.T)
        self.period, self.sent, self.on = 1.0 / rate, 0, threading.Event()
        self.times: list[float] = []  # wall time of each joint state sent (its stamp)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        deadline = time.monotonic()
        while not self._stop.is_set():
            if not self.on.wait(0.1):
                deadline = time.monotonic()
                continue
            deadline += self.period
            delay = deadline - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            ns = time.time_ns()
            self.times.append(ns * 1e-9)
            sec, nanosec = divmod(ns, 1_000_000_000)
            for k, (pub, enc, n) in enumerate(self.topics):
                values = self.q if k == 0 else np.full(n, 0.1)
                pub.publish(enc.encode(sec, nanosec, values, np.zeros(n), np.zeros(n)))
            self.sent += 1

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process, all its threads (Linux /proc)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def node_ratio(seconds: float, rate: float = 250.0
               ) -> tuple[float, float, int, float, np.ndarray]:
    """(joint states used / published, commands / published, published, controller CPU
    seconds per published joint state, round trips s) over `seconds`; commands are those
    stamped while the states were sent. A round trip: from
    sending the joint state a command was computed from (the newest sent before the
    command's stamp, the controller's wall-clock time of taking it) to the command's
    arrival here."""
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 99)))
    from hand_runtime.loopback import apply_loopback_default

    apply_loopback_default()
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState

    from hand_runtime.testing import NodeProcess, spin_until

    hand = load_hand("pupin")
    rclpy.init()
    node = rclpy.create_node("control_cycle_bench")
    used: list[int] = []
    commands = [0]  # for the warm-up
    trips: list = []  # (command stamp, round trip s)

    def on_diag(msg) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if "joint_states_used" in values and "hand_control" in status.name:
                used.append(int(values["joint_states_used"]))

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
    feeder = _Feeder(node, hand, rate)

    def on_command(msg) -> None:
        arrived = time.time()
        commands[0] += 1
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        k = bisect.bisect_right(feeder.times, stamp)
        if k:
            trips.append((stamp, arrived - feeder.times[k - 1]))

    node.create_subscription(JointState, "/hand/actuator_commands", on_command, 100)

    def settled() -> int:
        """The controller's counter once it stopped changing (every message taken)."""
        spin_until(node, lambda: False, 0.3)
        start = len(used)
        assert spin_until(node, lambda: len(used) >= start + 2 and used[-1] == used[-2], 20)
        return used[-1]

    try:
        with NodeProcess([sys.executable, "-m", "hand_control.controller_node", "--ros-args",
                          "-p", "diagnostics_period:=0.2"]) as ctl:
            feeder.on.set()  # warm up: discovery, first allocations
            assert spin_until(node, lambda: commands[0] > 250, 60), ctl.output[-2000:]
            feeder.on.clear()
            before, sent0 = settled(), feeder.sent
            trips.clear()
            cpu0 = _cpu_seconds(ctl.proc.pid)
            feeder.on.set()
            spin_until(node, lambda: False, seconds)
            feeder.on.clear()
            cpu = _cpu_seconds(ctl.proc.pid) - cpu0
            after, sent = settled(), feeder.sent - sent0
            # updates while the states came (not the floor's hold commands after them)
            window = (feeder.times[sent0], feeder.times[-1] + 1.0 / rate)
            trips[:] = [trip for stamp, trip in trips if window[0] <= stamp <= window[1]]
            got = len(trips)
    finally:
        feeder.close()
        node.destroy_node()
        rclpy.shutdown()
    return (after - before) / sent, got / sent, sent, cpu / sent, np.array(trips)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cycles", type=int, default=2000, help="updates to time")
    parser.add_argument("--node-seconds", type=float, default=10.0,
                        help="seconds of 250 Hz joint states to feed the node")
    parser.add_argument("--skip-node", action="store_true",
                        help="only the in-process update and tracking")
    args = parser.parse_args()
    if not args.skip_node:
        load = os.getloadavg()[0]
        states, commands, sent, cpu, trips = node_ratio(args.node_seconds)
        print(f"controller_node on rclpy, {sent} joint states at 250 Hz (load {load:.1f} on "
              f"{os.cpu_count()} cores): used / published {states:.4f}, commands / "
              f"published {commands:.4f} (goal 1)")
        print(f"{'':16s} its CPU per joint state {1e3 * cpu:.2f} ms, all threads: "
              f"{cpu / 4e-3:.2f} of the 4 ms period (< 1 leaves a core time to spare)")
        if len(trips):
            print(f"{'':16s} joint state -> command round trip p50 {1e3 * np.median(trips):.2f} "
                  f"ms, p99 {1e3 * np.percentile(trips, 99):.2f} ms (update included)")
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
