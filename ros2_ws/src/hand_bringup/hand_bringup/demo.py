"""`make demo`: skill capture into the simulated Pupin hand, end to end over DDS.

For each grasp (default: cylindrical, then precision on the 2.75 cm sphere of seed
004_e10886e0809e0078) the demo launches demo.launch.yaml: the simulated demonstrator
(a human hand in front of a simulated Kinect v1), the capture node (coloured markers ->
human joint angles -> robot /hand/joint_targets), the simulated hand with the grasp's
object in its palm, its controller and an MCAP recorder; every node in its own process.
The robot follows what the capture sees for --phase-time seconds of sim time, then the
launch stops and the next grasp starts in a fresh simulator (a scene is fixed when the
simulator starts, and the two grasps need different objects in the palm).

Afterwards it reads each phase's bag back and prints a summary table: capture error
against the demonstrator's ground truth (joints and markers), joint tracking RMS (robot
joint states against the targets the controller received), peak tendon tension against
the 89 N rating, and whether the object was held after the release and how far it moved
(hand_sim's grasp evaluation over /tf and the fingertip wrenches for the 2 s after the
release, and MuJoCo's contacts in the recorded state at the end of them). It writes, under
--out: one bag per phase (bags/NN_<grasp>), a plot per phase (joints vs targets, tendon
tensions), hold.png (the robot hand at the end of the sphere grasp, rendered offscreen
with MuJoCo on EGL from the recorded state), summary.txt and each launch's log (logs/).

Examples:
  make demo                                  cylindrical, then precision (the default)
  make demo ARGS="--grasp lateral"           one lateral grasp of the box
  make demo ARGS="--grasp power --phase-time 12"
  python -m hand_bringup.demo --help

Grasps and the object presented to the robot: cylindrical -> cylinder (across the palm),
top and lateral -> box (on the palm), power and precision -> sphere (where the
robot's fingertips meet in the demonstrated closed posture, retargeted:
demo_presenter.py), pinch and open_close -> none.
The demo refuses to run while another hand is on this ROS_DOMAIN_ID.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering, before mujoco is imported

import numpy as np  # noqa: E402

import rclpy  # noqa: E402
from rclpy.node import Node  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402
from hand_description import load_hand  # noqa: E402
from hand_runtime.loopback import apply_loopback_default  # noqa: E402
from hand_runtime.testing import spin_until  # noqa: E402
from hand_runtime.type_names import srv_type  # noqa: E402
from hand_sim.grasp_trajectories import GRASPS, PHASES  # noqa: E402  (the demonstrator's)

from hand_bringup.demo_analysis import RELEASE_WINDOW_S  # noqa: E402
from hand_bringup.demo_scenes import scene_for  # noqa: E402

DEFAULT_GRASPS = ("cylindrical", "precision")
TIME_LIMIT_S = 180.0  # issue 14: the demo ends by itself in under 3 minutes
PROGRESS_S = 3.0  # wall seconds between progress lines
# The demonstrator (speed 1) has closed its grasp this long after its first frame: rest,
# preshape and close segments of hand_sim.grasp_trajectories.PHASES.
DEMO_CLOSED_S = sum(d for name, d in PHASES[:3])
SETTLED_SPEED = 0.1  # rad/s: every robot joint slower than this ...
SETTLED_FOR = 0.3  # s of sim time: ... for this long, and the robot holds its grasp
RELEASE_LATEST_S = 5.0  # s after the demonstrator began: release even if still moving
RELEASED = re.compile(r"at sim time ([0-9.]+) s")  # hand_sim's release_object reply


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m hand_bringup.demo", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--grasp", action="append", choices=sorted(GRASPS),
                        help="a grasp for the demonstrator to show, repeat for several "
                        f"(default: {' then '.join(DEFAULT_GRASPS)})")
    parser.add_argument("--out", type=Path, default=Path("out/demo"),
                        help="output folder (default out/demo; its bags/ and logs/ are "
                        "replaced)")
    parser.add_argument("--phase-time", type=float, default=9.0,
                        help="seconds of SIM time each grasp may run at most (default 9); "
                        f"it ends {RELEASE_WINDOW_S:g} s after the release (the "
                        f"demonstrator has closed {DEMO_CLOSED_S:g} s after its first "
                        "frame; the release follows once the robot's joints settle, by "
                        f"{RELEASE_LATEST_S:g} s at the latest)")
    parser.add_argument("--max-wall", type=float, default=45.0,
                        help="wall seconds a grasp may take at most, whatever the sim "
                        "reached (default 45)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    grasps = args.grasp or list(DEFAULT_GRASPS)
    if args.phase_time <= 0 or args.max_wall <= 0:
        print("demo: error: --phase-time and --max-wall must be > 0", file=sys.stderr)
        return 2
    started = time.monotonic()
    apply_loopback_default()  # this process and every node it launches stay on loopback
    clash = hand_already_running()
    if clash:
        domain = os.environ.get("ROS_DOMAIN_ID", "0")
        print(f"demo: error: {clash} is already running on ROS_DOMAIN_ID={domain}; the demo "
              f"would command it and mix its topics with its own. Stop it, or run the demo "
              f"on a domain of its own: ROS_DOMAIN_ID=<0-101, not {domain}> make demo",
              file=sys.stderr)
        return 2
    hand = load_hand("pupin")
    out = args.out
    for sub in ("bags", "logs", "scenes"):
        shutil.rmtree(out / sub, ignore_errors=True)
    (out / "logs").mkdir(parents=True, exist_ok=True)
    steps = len(grasps) + 2
    print(f"demo [1/{steps}]: fitting the demonstrator's subject skeleton for the capture "
          "node (from its true markers: it never holds the flat calibration pose)", flush=True)
    from hand_bringup.demo_subject import write_demonstrator_subject
    subject = write_demonstrator_subject(out / "subject.yaml")
    bags, notes = [], []
    for i, grasp in enumerate(grasps, 1):
        bag = out / "bags" / f"{i:02d}_{grasp}"
        scene, where = scene_for(grasp), ""
        if scene == "sphere":  # presented where the demonstrated grasp closes
            from hand_bringup.demo_presenter import write_presented_sphere
            path, centre, misfit = write_presented_sphere(grasp, hand,
                                                          out / "scenes" / f"{grasp}.yaml")
            scene = str(path)
            where = (f", presented at ({', '.join(f'{1000 * v:.0f}' for v in centre)}) mm "
                     f"where the grasp's fingertips meet ({1000 * misfit:.1f} mm RMS misfit)")
        print(f"demo [{i + 1}/{steps}]: '{grasp}' grasp, scene '{scene_for(grasp)}'{where}: "
              f"demonstrator, capture, sim, controller, recorder (hand launch hand_bringup "
              f"demo.launch.yaml grasp:={grasp} scene:={scene})", flush=True)
        try:
            ok, released = run_phase(grasp, scene, bag, subject,
                                     out / "logs" / f"{i:02d}_{grasp}.log", args, notes)
        except KeyboardInterrupt:  # run_phase has stopped its nodes
            print("demo: interrupted", file=sys.stderr)
            return 130
        if not ok:
            return 1
        bags.append((grasp, bag, released))
    print(f"demo [{steps}/{steps}]: reading the bags back, plotting, rendering", flush=True)
    from hand_bringup.demo_report import report
    return report(hand, bags, out, started, TIME_LIMIT_S, notes)


def hand_already_running(discovery_s: float = 4.5) -> str | None:
    """The full name of a hand node (sim, controller, bridge) already on this domain.
    Fast DDS finds a running participant when it next announces itself (every 3 s), so
    this looks for up to `discovery_s` and answers as soon as one is seen."""
    rclpy.init(args=[])
    node = rclpy.create_node("demo_probe")
    found: list[str] = []

    def look() -> bool:
        for name, ns in node.get_node_names_and_namespaces():
            if ns == "/hand" and name in ("hand_sim", "hand_control", "hand_servo_bridge",
                                          "demonstrator", "hand_capture"):
                found.append(f"{ns}/{name}")
                return True
        return False

    try:
        spin_until(node, look, discovery_s)
        return found[0] if found else None
    finally:
        node.destroy_node()
        rclpy.shutdown()


class PhaseWatch:
    """Live counts for the progress lines (the summary is computed from the bag)."""

    def __init__(self, node: Node) -> None:
        self.sim_time: float | None = None
        self.demo_start: float | None = None  # sim time of the first ground-truth frame
        self.targets, self.captured, self.truth_frames, self.peak = 0, 0, 0, 0.0
        self.moving_at: float | None = None  # sim time a robot joint last moved fast
        self.released: float | None = None  # sim time the presenter let go
        self.release_failed = False
        self.scene_object = True  # there is an object to release
        js = JointState
        node.create_subscription(js, "/hand/joint_states", self._joints, 10)
        node.create_subscription(js, "/hand/tendon_forces", self._tendons, 10)
        node.create_subscription(js, "/hand/capture/human_joint_states", self._captured, 10)
        node.create_subscription(js, "/hand/demonstrator/joint_states", self._truth, 10)
        node.create_subscription(JointTrajectory,
                                 "/hand/joint_targets", self._target, 10)

    def _truth(self, msg) -> None:
        self.truth_frames += 1

    def _joints(self, msg) -> None:
        self.sim_time = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        if self.demo_start is None and self.truth_frames:  # the first step after resuming
            self.demo_start = self.sim_time
        if self.moving_at is None or np.max(np.abs(msg.velocity), initial=0.0) > SETTLED_SPEED:
            self.moving_at = self.sim_time

    def settled(self) -> bool:
        """Every robot joint has been slower than SETTLED_SPEED for SETTLED_FOR s."""
        return (self.sim_time is not None and self.moving_at is not None
                and self.sim_time - self.moving_at >= SETTLED_FOR)

    def release_due(self, latest: float) -> bool:
        """Time to let go: the demonstrated grasp has closed and the robot holds still, or
        `latest` s have passed since the demonstrator began."""
        t = self.demonstrated()
        return (self.released is None and not self.release_failed and t >= DEMO_CLOSED_S
                and (self.settled() or t >= latest))

    def done(self, phase_time: float) -> bool:
        """The hold window after the release has been seen, or the phase time is up."""
        if (self.released is not None and self.sim_time is not None
                and self.sim_time >= self.released + RELEASE_WINDOW_S + 0.2):
            return True
        return self.demonstrated() >= phase_time

    def _tendons(self, msg) -> None:
        self.peak = max(self.peak, float(np.max(msg.effort, initial=0.0)))

    def _captured(self, msg) -> None:
        self.captured += 1

    def _target(self, msg) -> None:
        self.targets += 1

    def demonstrated(self) -> float:
        """Sim seconds since the demonstrator's first frame (0 before it)."""
        if self.demo_start is None or self.sim_time is None:
            return 0.0
        return self.sim_time - self.demo_start

    def line(self, grasp: str, until: float) -> str:
        released = ("" if self.released is None or self.demo_start is None else
                    f" | released at {self.released - self.demo_start:.1f} s")
        return (f"  {grasp}: sim {self.demonstrated():4.1f}/{until:.0f} s since the "
                f"demonstrator began | capture {self.captured} frames, {self.targets} joint "
                f"targets | peak tendon tension {self.peak:.1f} N{released}")


# The recorder logs "recording <topic> [<type>]" once it has subscribed to a topic.
RECORDING = ("recording /hand/joint_states ", "recording /hand/joint_targets ",
             "recording /hand/capture/human_joint_states ")


def _call(node: Node, type_name: str, name: str, **fields) -> bool:
    """Call a service of the simulator; True when it answered with success."""
    reply = _reply(node, type_name, name, **fields)
    return bool(reply is not None and reply.success)


def _reply(node: Node, type_name: str, name: str, **fields) -> Any:
    """A service's response (None when it did not answer)."""
    srv = srv_type(type_name)
    client = node.create_client(srv, name)
    try:
        if not client.wait_for_service(timeout_sec=30):
            return None
        future = client.call_async(srv.Request(**fields))
        rclpy.spin_until_future_complete(node, future, timeout_sec=10)
        return future.result() if future.done() else None
    finally:
        node.destroy_client(client)


def release(node: Node, watch: PhaseWatch, grasp: str, notes: list[str]) -> None:
    """Ask the sim's presenter to let go; note the sim time it did (from its reply)."""
    reply = _reply(node, "std_srvs/srv/Trigger", "/hand/sim/release_object")
    found = RELEASED.search(reply.message) if reply is not None and reply.success else None
    if found is None:
        notes.append(f"{grasp}: the sim did not release the object ("
                     f"{'no answer' if reply is None else reply.message}): 'held' is not "
                     "judged")
        watch.release_failed = True  # no window to wait for: run out the phase time
        return
    watch.released = float(found.group(1))


def run_phase(grasp: str, scene: str, bag: Path, subject: Path, log: Path, args,
              notes: list[str]) -> tuple[bool, float | None]:
    """One phase. The sim, controller and capture start (demo.launch.yaml without the
    demonstrator and its recorder; the sim's presenter holds the object); the sim is
    paused and reset (sim time 0, nothing recorded yet has moved); the recorder starts
    and, once it records the hand's and the capture's topics, the demonstrator; the sim
    runs on from its first frame. Once the demonstrated grasp has closed and the robot's
    joints have settled, the presenter releases the object; the phase ends
    RELEASE_WINDOW_S later (or after --phase-time s of sim time).
    (True if it ran and left a bag, the sim time of the release or None); what went
    wrong on the way goes into ``notes``."""
    from hand_bringup.executables import package_share_directory

    config = package_share_directory("hand_bringup") / "config"
    here = [sys.executable, "-m", "hand_bringup"]
    launch_cmd = here + ["launch", "hand_bringup", "demo.launch.yaml", f"grasp:={grasp}",
                         f"scene:={scene}", f"subject:={subject}",
                         "demonstrator:=false", "record:=false"]
    recorder_cmd = here + ["run", "hand_bag", "recorder_node", "--ros-args", "-r",
                           "__node:=hand_bag_recorder", "--params-file",
                           str(config / "recorder.yaml"), "--params-file",
                           str(config / "demo_recorder.yaml"), "-p", f"output:={bag}"]
    demo_cmd = here + ["run", "hand_sim", "demonstrator_node", "--ros-args", "-r",
                       "__node:=demonstrator", "--params-file", str(config / "demonstrator.yaml"),
                       "-p", f"grasp:={grasp}", "-p", "loop:=false", "-p", "calibration_s:=0.0"]
    logs = {name: log.with_name(f"{log.stem}_{name}.log")
            for name in ("launch", "recorder", "demonstrator")}
    files = {name: path.open("w") for name, path in logs.items()}
    procs: dict[str, subprocess.Popen] = {}

    def start(name: str, cmd: list[str]) -> None:
        procs[name] = subprocess.Popen(cmd, stdout=files[name], stderr=subprocess.STDOUT)

    def alive() -> bool:
        return all(p.poll() is None for p in procs.values())

    start("launch", launch_cmd)
    rclpy.init(args=[])
    node = rclpy.create_node("demo_watch")
    watch = PhaseWatch(node)
    watch.scene_object = scene_for(grasp) != "empty"
    try:
        if not (spin_until(node, lambda: watch.sim_time is not None or not alive(), 60)
                and alive() and _call(node, "std_srvs/srv/SetBool", "/hand/sim/pause", data=True)
                and _call(node, "std_srvs/srv/Trigger", "/hand/sim/reset")):
            print(f"demo: error: the simulator did not come up, pause and reset within "
                  f"60 s (log: {logs['launch']})", file=sys.stderr)
            return False, None
        watch.sim_time = None  # sim time starts over
        start("recorder", recorder_cmd)
        if not spin_until(node, lambda: all(r in logs["recorder"].read_text()
                                            for r in RECORDING) or not alive(), 60):
            print(f"demo: error: the recorder did not record the hand within 60 s (log: "
                  f"{logs['recorder']})", file=sys.stderr)
            return False, None
        start("demonstrator", demo_cmd)
        spin_until(node, lambda: watch.truth_frames > 0 or not alive(), 60)
        if not _call(node, "std_srvs/srv/SetBool", "/hand/sim/pause", data=False):
            print("demo: error: the simulator did not resume", file=sys.stderr)
            return False, None
        begun = next_line = time.monotonic()
        latest = min(RELEASE_LATEST_S, args.phase_time - RELEASE_WINDOW_S - 0.2)
        while alive():
            if watch.done(args.phase_time):
                break
            if watch.scene_object and watch.release_due(latest):
                release(node, watch, grasp, notes)
                print(watch.line(grasp, args.phase_time), flush=True)
            if time.monotonic() - begun > args.max_wall:
                print(f"  {grasp}: stopped after {args.max_wall:.0f} s of wall time, at "
                      f"{watch.demonstrated():.1f} s of sim time (this machine is "
                      "slower than real time)", flush=True)
                break
            if time.monotonic() >= next_line:
                print(watch.line(grasp, args.phase_time), flush=True)
                next_line += PROGRESS_S
            rclpy.spin_once(node, timeout_sec=0.05)
        print(watch.line(grasp, args.phase_time), flush=True)
    finally:
        node.destroy_node()
        rclpy.shutdown()
        for name in ("demonstrator", "recorder", "launch"):  # the recorder finishes its bag
            proc = procs.get(name)
            if proc is not None and proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
        for f in files.values():
            f.close()
    for name, proc in procs.items():
        if (name == "recorder" and proc.returncode not in (0, -signal.SIGINT, 130)
                and list(bag.glob("*.mcap"))):
            # it died on the way out (seen: SIGSEGV at shutdown on a loaded machine): what it
            # flushed is on disk; hand_bag's reindex writes the summaries it did not
            from hand_bag.bag_repair import reindex
            reindex(bag)
            notes.append(f"the recorder ended with code {proc.returncode} (log: "
                         f"{logs['recorder']}); its bag was reindexed (hand bag reindex), the "
                         "last second of messages may be missing")
            continue
        if proc.returncode not in (0, -signal.SIGINT, 130):
            print(f"demo: error: the {name} ended with code {proc.returncode}; last lines of "
                  f"{logs[name]}:\n" + "\n".join(logs[name].read_text().splitlines()[-15:]),
                  file=sys.stderr)
            return False, None
    if not (bag / "metadata.yaml").is_file():
        print(f"demo: error: the recorder left no finished bag in {bag} (log: "
              f"{logs['recorder']})", file=sys.stderr)
        return False, None
    return True, watch.released


if __name__ == "__main__":
    raise SystemExit(main())
