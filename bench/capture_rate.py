"""Skill capture: processing time per RGB-D frame against the 33.3 ms period of 30 Hz, and
the end-to-end latency from image stamp to published joint target.

1. Per frame (frames of the simulated demonstrator rendered beforehand, so rendering is
   not counted): decode the two sensor_msgs/Image buffers, detect and label the markers,
   fit the skeleton, filter, retarget. Goal (issue 11): median time / 33.3 ms < 0.5.
   For comparison in the same run: the skeleton fit alone, and the colour segmentation
   alone.
   The images are generated sensor_msgs/Image messages, serialized and deserialized by
   rclpy as a subscriber receives them (uint8[] data as array.array).
2. Over rclpy (Fast DDS, loopback profile): demonstrator_node -> capture_node
   (retarget:=true) -> this probe; latency = arrival of /hand/joint_targets - the image
   stamp (carried by the human joint states the node publishes just before it), and the
   share of the camera's frames answered with a target (targets / 30 Hz).

    python bench/capture_rate.py [--frames 60] [--grasp cylindrical] [--no-dds]
"""

from __future__ import annotations

import argparse
import array
import os
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
# a domain of its own, DDS on loopback (the workspace's Fast DDS profile) for this process
# and the nodes it starts
os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 99)))
from hand_runtime.loopback import apply_loopback_default  # noqa: E402

apply_loopback_default()

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "ros2_ws/src/hand_skill_capture/test"))
import demonstrator_capture as dc  # noqa: E402

from hand_skill_capture import skeleton as sk  # noqa: E402
from hand_skill_capture.capture_pipeline import HandCapture  # noqa: E402
from hand_skill_capture.image_input import decode_depth, decode_rgb  # noqa: E402
from hand_skill_capture.marker_tracker import MarkerDetector, MarkerLabeller  # noqa: E402
from hand_skill_capture.retarget import Retargeter  # noqa: E402

PERIOD = 1.0 / 30.0


def _image(pixels: np.ndarray, encoding: str) -> object:
    """A sensor_msgs/Image of these pixels as a subscriber gets it (through CDR)."""
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import Image

    pixels = np.ascontiguousarray(pixels)
    msg = Image(height=pixels.shape[0], width=pixels.shape[1], encoding=encoding,
                step=pixels.strides[0])
    msg.data = array.array("B", pixels.tobytes())
    return deserialize_message(serialize_message(msg), Image)


def subject(demo: dc.Demonstrator) -> sk.HandSkeleton:
    truth = np.array([dc.render_pose(demo, q)[2] for q in dc.calibration_sequence()])
    return sk.calibrate(truth[:6], truth[6:])


def per_frame(grasp: str, frames: int) -> tuple[float, float, float, sk.HandSkeleton]:
    with dc.Demonstrator("open_close") as demo:
        skel = subject(demo)
    with dc.Demonstrator(grasp) as demo:
        k = demo.intrinsics.K
        shots = [demo.frame(i / 30.0) for i in range(frames)]
    msgs = [(_image(f.rgb, "rgb8"), _image(f.depth_mm, "16UC1")) for f in shots]
    cap, det, lab, ret = HandCapture(skel), MarkerDetector(), MarkerLabeller(), Retargeter.from_yaml()
    total, fit_only, seg_only = [], [], []
    for i, (rgb_msg, depth_msg) in enumerate(msgs):
        t = i / 30.0
        start = time.perf_counter()
        rgb, depth = decode_rgb(rgb_msg), decode_depth(depth_msg)
        s0 = time.perf_counter()
        det.class_map(rgb)
        seg_only.append(time.perf_counter() - s0)
        points, conf = lab.label(det.detect(rgb, depth, k), cap.predicted_points(t))
        s1 = time.perf_counter()
        out = cap.process(t, points, conf)
        fit_only.append(time.perf_counter() - s1)
        if out is not None:
            ret(out.angles)
        total.append(time.perf_counter() - start - seg_only[-1])  # segmentation counted once
    return statistics.median(total), statistics.median(fit_only), statistics.median(seg_only), skel


def latency(skel: sk.HandSkeleton, seconds: float) -> list[float]:
    import rclpy
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory

    from hand_runtime.testing import NodeProcess, spin_until

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "subject.yaml"
        skel.to_yaml(path)
        rclpy.init(args=[])
        node = rclpy.create_node("capture_bench")
        arrivals: list[float] = []
        image_stamp: list[float] = []  # of the latest human joint states

        def on_human(msg: JointState) -> None:
            image_stamp[:] = [msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec]

        def on_target(msg: JointTrajectory) -> None:
            if image_stamp:
                arrivals.append(time.time() - image_stamp[0])

        # the node publishes each frame's human joint states (the image stamp) just before
        # its joint target (stamped 0: start on arrival); one reliable writer each, in order
        node.create_subscription(JointState, "/hand/capture/human_joint_states", on_human, 50)
        node.create_subscription(JointTrajectory, "/hand/joint_targets", on_target, 50)
        demo = NodeProcess([sys.executable, "-m", "hand_sim.demonstrator_node", "--ros-args",
                            "-p", "grasp:=open_close"])
        cap = NodeProcess([sys.executable, "-m", "hand_skill_capture.capture_node", "--ros-args",
                           "-p", f"subject_file:={path}", "-p", "retarget:=true",
                           "-p", "debug_image:=false"])
        try:
            with demo, cap:
                spin_until(node, lambda: len(arrivals) >= 5, 60)
                arrivals.clear()
                spin_until(node, lambda: False, seconds)
                if not arrivals:
                    print(cap.output[-2000:], demo.output[-2000:], file=sys.stderr)
        finally:
            node.destroy_node()
            rclpy.shutdown()
        return arrivals


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--grasp", default="cylindrical")
    parser.add_argument("--seconds", type=float, default=8.0, help="rclpy latency run, s")
    parser.add_argument("--no-dds", action="store_true", help="skip the end-to-end run")
    args = parser.parse_args()
    total, fit, seg, skel = per_frame(args.grasp, args.frames)
    print(f"capture per frame ({args.grasp}, {args.frames} frames, median): {total * 1e3:.1f} ms "
          f"= {total / PERIOD:.2f} x the 33.3 ms period (goal < 0.5)")
    print(f"  of which skeleton fit + filter {fit * 1e3:.1f} ms; colour segmentation alone "
          f"{seg * 1e3:.1f} ms")
    if not args.no_dds:
        lat = latency(skel, args.seconds)
        if lat:
            print(f"end to end, image stamp -> /hand/joint_targets over rclpy: median "
                  f"{statistics.median(lat) * 1e3:.1f} ms, 95th percentile "
                  f"{np.percentile(lat, 95) * 1e3:.1f} ms ({len(lat)} targets in "
                  f"{args.seconds:g} s = {len(lat) / args.seconds:.1f} Hz; "
                  f"{statistics.median(lat) / PERIOD:.2f} x the frame period)")
            # below 1: frames the camera sent that the capture never answered (rendering,
            # processing, or images lost on the way: best effort drops whole 0.9 MB frames)
            print(f"targets / camera frames: {len(lat) / args.seconds * PERIOD:.2f} "
                  f"({len(lat) / args.seconds:.1f} of the demonstrator's 30 Hz)")
        else:
            print("end to end: no joint targets arrived")
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
