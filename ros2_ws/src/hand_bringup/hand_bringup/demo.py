"""`make demo`: the simulated hand grasps the sphere of seed 004, end to end over DDS.

`hand launch` starts the MuJoCo node and the computed-torque controller
(demo.launch.yaml); this process sends the power grasp of the sphere as one
/hand/joint_targets point (targets inside the sphere plus a feed-forward squeeze), watches
/hand/joint_states, /hand/tendon_forces, the fingertip wrenches and /tf, then prints a
summary (how far the sphere moved after first contact, which fingertips touch it) and
writes a CSV and a plot. Capture and bag recording join it as they are built.
"""

from __future__ import annotations

import argparse
import csv
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np

import hand_runtime as rt
from hand_runtime import convert, messages
from hand_description import load_hand
from hand_runtime.testing import spin_until
from hand_control.grasps import SPHERE_CLOSE_TIME, sphere_power_grasp
from hand_sim.grasp_evaluation import evaluate_messages


class Watcher:
    """Keeps the latest of each state topic and a row per joint-state message."""

    def __init__(self, node: rt.Node, hand) -> None:
        self.hand, self.rows, self.latest, self.history = hand, [], {}, {}
        js = rt.msg_type("sensor_msgs/msg/JointState")
        node.create_subscription(js, "/hand/joint_states", self._joints, 100)
        node.create_subscription(js, "/hand/tendon_forces", self._keep("tendons"), 100)
        node.create_subscription(rt.msg_type("tf2_msgs/msg/TFMessage"), "/tf",
                                 self._keep("tf"), 10)
        for finger in hand.finger_names:
            node.create_subscription(rt.msg_type("geometry_msgs/msg/WrenchStamped"),
                                     f"/hand/{finger}/tip_wrench", self._keep(finger), 10)

    def _keep(self, key):
        def keep(msg) -> None:
            self.latest[key] = msg
            if key != "tendons":  # /tf and the tip wrenches, for the grasp evaluation
                self.history.setdefault(key, []).append(msg)
        return keep

    def _joints(self, msg) -> None:
        self.latest["joints"] = msg
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        tension = self.latest["tendons"].effort if "tendons" in self.latest else []
        self.rows.append([t, *msg.position, float(np.max(tension, initial=0.0))])

    def sim_time(self) -> float:
        """Stamp of the latest joint state, s (sim time)."""
        js = self.latest.get("joints")
        return 0.0 if js is None else js.header.stamp.sec + 1e-9 * js.header.stamp.nanosec

    def tip_forces(self) -> dict[str, float]:
        out = {}
        for f in self.hand.finger_names:
            if f in self.latest:
                v = self.latest[f].wrench.force
                out[f] = float(np.linalg.norm([v.x, v.y, v.z]))
        return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("out/demo"), help="output folder")
    parser.add_argument("--hold", type=float, default=3.0,
                        help="seconds of sim time to watch the held grasp (the evaluation "
                        "needs 3 s after the first fingertip contact)")
    args = parser.parse_args(argv)
    hand = load_hand("pupin")
    clash = hand_already_running()
    if clash:
        domain = os.environ.get("ROS_DOMAIN_ID", "0")
        print(f"demo: error: {clash} is already running on ROS_DOMAIN_ID={domain}; the demo "
              f"would command it and mix its topics with its own. Stop it, or run the demo "
              f"on a domain of its own: ROS_DOMAIN_ID=<0-101, not {domain}> make demo",
              file=sys.stderr)
        return 2
    print("demo: starting the simulated hand (hand launch hand_bringup demo.launch.yaml)")
    launch = subprocess.Popen([sys.executable, "-m", "hand_bringup", "launch", "hand_bringup",
                               "demo.launch.yaml"])
    try:
        return run(hand, args)
    finally:
        launch.send_signal(signal.SIGINT)
        launch.wait(timeout=30)


def hand_already_running(discovery_s: float = 2.0) -> str | None:
    """The full name of a hand node (sim, controller, bridge) already on this domain."""
    rt.init(args=[])
    node = rt.Node("demo_probe")
    try:
        spin_until(node, lambda: False, discovery_s)  # let discovery settle
        for name, ns in node.get_node_names_and_namespaces():
            if ns == "/hand" and name in ("hand_sim", "hand_control", "hand_servo_bridge"):
                return f"{ns}/{name}"
        return None
    finally:
        node.destroy_node()
        rt.shutdown()


def run(hand, args) -> int:
    rt.init(args=[])
    node = rt.Node("demo_teleop")
    try:
        watch = Watcher(node, hand)
        if not spin_until(node, lambda: "joints" in watch.latest, 60):
            print("demo: no /hand/joint_states after 60 s", file=sys.stderr)
            return 1
        reset = node.create_client(rt.srv_type("std_srvs/srv/Trigger"), "/hand/sim/reset")
        reset.wait_for_service(10)
        convert.call(node, reset, messages.srv_type("std_srvs/srv/Trigger").Request(), 10)
        targets = node.create_publisher(rt.msg_type("trajectory_msgs/msg/JointTrajectory"),
                                        "/hand/joint_targets", 10)
        controller_up = node.create_subscription(
            rt.msg_type("sensor_msgs/msg/JointState"), "/hand/controller/state",
            watch._keep("controller"), 10)
        if not spin_until(node, lambda: "controller" in watch.latest, 60):
            print("demo: no /hand/controller/state after 60 s", file=sys.stderr)
            return 1
        del controller_up
        print("demo: the controller closes the hand on the 2.75 cm sphere (seed 004)")
        targets.publish(grasp_message(hand))
        watch.rows.clear()
        watch.history.clear()
        # watch for the close plus the hold window in SIM time (the simulator may run
        # slower than the wall clock on a loaded machine; the grasp is judged on sim time)
        sent = watch.sim_time()
        span = SPHERE_CLOSE_TIME + 0.5 + args.hold
        if not spin_until(node, lambda: watch.sim_time() - sent >= span, 30 + 10 * span):
            print("demo: the simulator fell behind; judging the grasp on what came in",
                  file=sys.stderr)
        summary(hand, watch)
        write_csv(args.out / "grasp.csv", hand, watch.rows)
        write_plot(args.out / "grasp.png", hand, watch.rows)
    finally:
        node.destroy_node()
        rt.shutdown()
    return 0


def grasp_message(hand):
    """One JointTrajectory point: the sphere power grasp, reached in SPHERE_CLOSE_TIME."""
    names, positions, efforts = sphere_power_grasp(hand)
    point = rt.msg_type("trajectory_msgs/msg/JointTrajectoryPoint")(
        positions=positions, effort=efforts)
    point.time_from_start.sec, point.time_from_start.nanosec = divmod(
        round(SPHERE_CLOSE_TIME * 1e9), 1_000_000_000)
    return rt.msg_type("trajectory_msgs/msg/JointTrajectory")(joint_names=names,
                                                               points=[point])


def summary(hand, watch: Watcher) -> None:
    joints = dict(zip(watch.latest["joints"].name, watch.latest["joints"].position))
    forces = watch.tip_forces()
    print("\ndemo summary")
    print(f"  joint-state messages: {len(watch.rows)}")
    print("  flexion (rad): " + ", ".join(f"{f} {joints[f + '_mcp']:.2f}/{joints[f + '_pip']:.2f}"
                                          f"/{joints[f + '_dip']:.2f}" for f in hand.finger_names))
    print("  fingertip contact force (N): " + ", ".join(f"{f} {v:.1f}" for f, v in forces.items()))
    print(f"  max tendon tension: {max(r[-1] for r in watch.rows):.1f} N "
          f"(rated {hand.rated_tension:.0f} N)")
    grasp = evaluate_messages(watch.history.get("tf", []),
                              {f: watch.history.get(f, []) for f in hand.finger_names},
                              hand.finger_names)
    for line in grasp.lines():
        print(f"  {line}")
    print("  note: capture and bag recording are not part of the demo yet")


def write_csv(path: Path, hand, rows: list) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["t", *hand.joint_names, "max_tendon_tension"])
        writer.writerows(rows)
    print(f"  wrote {path} ({len(rows)} rows)")


def write_plot(path: Path, hand, rows: list) -> None:
    """Flexion of each finger's joints and the largest tendon tension over the grasp."""
    import matplotlib

    matplotlib.use("Agg")  # files only: no display needed
    import matplotlib.pyplot as plt

    data = np.asarray(rows)
    t = data[:, 0] - data[0, 0]
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for finger in hand.finger_names:
        columns = [1 + hand.joint_names.index(f"{finger}_{j}") for j in ("mcp", "pip", "dip")]
        top.plot(t, data[:, columns].sum(axis=1), label=finger)
    top.set_ylabel("mcp + pip + dip flexion (rad)")
    top.legend(loc="lower right")
    top.set_title("Pupin hand closing on the 2.75 cm sphere (seed 004)")
    bottom.plot(t, data[:, -1], color="black")
    bottom.axhline(hand.rated_tension, linestyle="--", color="red", label="rated tension")
    bottom.set_ylabel("max tendon tension (N)")
    bottom.set_xlabel("sim time (s)")
    bottom.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    print(f"  wrote {path}")


if __name__ == "__main__":
    raise SystemExit(main())
