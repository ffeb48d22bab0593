"""Simulated Kinect: time per RGB-D frame against the 33.3 ms period of 30 Hz.

Per frame of the demonstrator (640x480, the human22 hand mid-grasp, MUJOCO_GL=egl on
Mesa's llvmpipe unless set otherwise):
1. render: one MuJoCo pass, colour and depth read back together;
2. depth model: the Kinect v1 noise, shadow, edge and range model;
3. encode: both sensor_msgs/Image CDR payloads (what the node publishes).
For comparison, in the same run: MuJoCo's own `mujoco.Renderer` doing colour and depth as
two separate renders (what one would write first).

Goal (issue: demonstrator and simulated Kinect): (render + depth model) / 33.3 ms < 0.5,
so the capture node has the rest of the frame period.

    python bench/camera_render.py [--frames 60] [--grasp cylindrical]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402

from hand_sim.camera_encoders import ImageEncoder  # noqa: E402
from hand_sim.demonstrator import Demonstrator  # noqa: E402
from hand_sim.kinect import apply_depth_noise  # noqa: E402

PERIOD = 1.0 / 30.0


def _median_ms(samples: list[float]) -> float:
    return statistics.median(samples) * 1e3


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--grasp", default="cylindrical")
    args = parser.parse_args()

    with Demonstrator(args.grasp) as demo:
        kinect, intr = demo.kinect, demo.intrinsics
        rgb_enc = ImageEncoder("camera_rgb_optical_frame", intr.width, intr.height, "rgb8")
        depth_enc = ImageEncoder("camera_rgb_optical_frame", intr.width, intr.height, "16UC1")
        times: dict[str, list[float]] = {"render": [], "depth model": [], "encode": [],
                                         "two-pass mujoco.Renderer": []}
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
                if k >= 3:  # the first frames compile shaders
                    for key, dt in zip(times, (t1 - t0, t2 - t1, t3 - t2, t4 - t3)):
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
    print(f"(MUJOCO_GL={os.environ.get('MUJOCO_GL')}; {os.cpu_count()} CPUs; load average "
          f"{os.getloadavg()[0]:.2f} at the end: other processes share these cores)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
