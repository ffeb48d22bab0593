"""Simulated Kinect: time per RGB-D frame against the 33.3 ms period of 30 Hz.

Per frame of the demonstrator (640x480, the human22 hand mid-grasp, MUJOCO_GL=egl on
Mesa's llvmpipe unless set otherwise):
1. render: one MuJoCo pass, colour and depth read back together;
2. depth model: the Kinect v1 noise, shadow, edge and range model;
3. encode: both sensor_msgs/Image CDR payloads (what the node publishes).
For comparison, in the same run: MuJoCo's own `mujoco.Renderer` doing colour and depth as
two separate renders (what one would write first), and the generated rclpy Image filled
and serialized by rclpy (what publishing the message instead of our bytes costs: rclpy
converts and serializes it the same way inside publish).

Goal (issue: demonstrator and simulated Kinect): (render + depth model) / 33.3 ms < 0.5,
so the capture node has the rest of the frame period. With --node SECONDS it also runs
demonstrator_node in its own process and counts the colour frames a subscriber hears over
rclpy (loopback), against the 30 Hz it is asked for (a rate: a benchmark, not a test).

    python bench/camera_render.py [--frames 60] [--grasp cylindrical] [--node 10]
"""

from __future__ import annotations

import argparse
import array
import os
import random
import signal
import statistics
import subprocess
import sys
import time

os.environ.setdefault("MUJOCO_GL", "egl")
# A domain of its own on loopback (the workspace's Fast DDS profile): never the network.
os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 99)))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
from hand_runtime.loopback import apply_loopback_default  # noqa: E402

apply_loopback_default()

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402

from hand_runtime.testing import spin_until  # noqa: E402

from hand_sim.camera_encoders import ImageEncoder  # noqa: E402
from hand_sim.demonstrator import Demonstrator  # noqa: E402
from hand_sim.kinect import apply_depth_noise  # noqa: E402

PERIOD = 1.0 / 30.0


def _median_ms(samples: list[float]) -> float:
    return statistics.median(samples) * 1e3


def generated_images(rgb: np.ndarray, depth_mm: np.ndarray) -> None:
    """Both images as generated rclpy messages, serialized by rclpy."""
    for pixels, encoding, bpp in ((rgb, "rgb8", 3), (depth_mm, "16UC1", 2)):
        msg = Image(height=pixels.shape[0], width=pixels.shape[1], encoding=encoding,
                    step=pixels.shape[1] * bpp)
        msg.header.frame_id = "camera_rgb_optical_frame"
        data = array.array("B")
        data.frombytes(memoryview(pixels.astype(pixels.dtype.newbyteorder("<"),
                                                copy=False)).cast("B"))
        msg.data = data
        serialize_message(msg)


def node_rate(seconds: float) -> float:
    """Colour frames per second a subscriber hears from demonstrator_node (own process)."""
    proc = subprocess.Popen([sys.executable, "-m", "hand_sim.demonstrator_node"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = rclpy.create_node("camera_render_bench")
    stamps: list[float] = []
    node.create_subscription(Image, "/camera/rgb/image_raw", lambda m: stamps.append(
        time.monotonic()), qos_profile_sensor_data, raw=True)
    try:
        if not spin_until(node, lambda: len(stamps) >= 10, 120):  # past start-up
            raise RuntimeError("demonstrator_node sent no images")
        start = len(stamps)
        spin_until(node, lambda: False, seconds)
        heard = stamps[start - 1:]
        return (len(heard) - 1) / (heard[-1] - heard[0])
    finally:
        node.destroy_node()
        rclpy.shutdown()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=20)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--grasp", default="cylindrical")
    parser.add_argument("--node", type=float, default=0.0, metavar="SECONDS",
                        help="also measure demonstrator_node's frame rate over rclpy")
    args = parser.parse_args()

    with Demonstrator(args.grasp) as demo:
        kinect, intr = demo.kinect, demo.intrinsics
        rgb_enc = ImageEncoder("camera_rgb_optical_frame", intr.width, intr.height, "rgb8")
        depth_enc = ImageEncoder("camera_rgb_optical_frame", intr.width, intr.height, "16UC1")
        times: dict[str, list[float]] = {"render": [], "depth model": [], "encode": [],
                                         "two-pass mujoco.Renderer": [],
                                         "generated Image + serialize": []}
        cpu: list[float] = []  # process CPU time of render + depth model (all threads)
        baseline = mujoco.Renderer(demo.model, intr.height, intr.width)
        try:
            for k in range(args.frames + 3):
                demo.pose(1.0 + k / 30.0)
                c0 = time.process_time()
                t0 = time.perf_counter()
                rgb, depth = kinect.renderer.render(demo.data)
                t1 = time.perf_counter()
                depth_mm = apply_depth_noise(depth, kinect.noise, intr.focal, kinect.rng,
                                             kinect._bank)
                t2 = time.perf_counter()
                c1 = time.process_time()
                rgb_enc.encode(1, 0, rgb)
                depth_enc.encode(1, 0, depth_mm)
                t3 = time.perf_counter()
                baseline.update_scene(demo.data, "kinect")
                baseline.disable_depth_rendering()
                baseline.render()
                baseline.enable_depth_rendering()
                baseline.render()
                t4 = time.perf_counter()
                generated_images(rgb, depth_mm)
                t5 = time.perf_counter()
                if k >= 3:  # the first frames compile shaders
                    for key, dt in zip(times, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4)):
                        times[key].append(dt)
                    cpu.append(c1 - c0)
        finally:
            baseline.close()

    for key, samples in times.items():
        print(f"{key:26s} median {_median_ms(samples):6.2f} ms   "
              f"p90 {_median_ms(sorted(samples)[int(0.9 * len(samples)):]):6.2f} ms")
    frame = _median_ms(times["render"]) + _median_ms(times["depth model"])
    two_pass = _median_ms(times["two-pass mujoco.Renderer"])
    print(f"RGB-D frame (render + depth model): {frame:.2f} ms of {PERIOD * 1e3:.1f} ms")
    print(f"ratio frame / period: {frame / (PERIOD * 1e3):.2f} (goal < 0.5)")
    cpu_ms = _median_ms(cpu)
    print(f"CPU time of render + depth model per frame: {cpu_ms:.2f} ms, ratio "
          f"{cpu_ms / (PERIOD * 1e3):.2f} (what the wall time is on an idle machine; under "
          f"load the wall time grows with the other processes' share)")
    print(f"ratio one-pass render / two-pass mujoco.Renderer: "
          f"{_median_ms(times['render']) / two_pass:.2f}")
    print(f"ratio encode (our bytes) / generated Image + rclpy serialize: "
          f"{_median_ms(times['encode']) / _median_ms(times['generated Image + serialize']):.2f}")
    if args.node > 0:
        rate = node_rate(args.node)
        print(f"demonstrator_node over rclpy: {rate:.1f} colour frames/s heard, ratio "
              f"{rate * PERIOD:.2f} of 30 Hz (goal 1.0; on a loaded 2-core machine the "
              "renderer gets less than a core)")
    print(f"(MUJOCO_GL={os.environ.get('MUJOCO_GL')}; {os.cpu_count()} CPUs; load average "
          f"{os.getloadavg()[0]:.2f} at the end: other processes share these cores)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
