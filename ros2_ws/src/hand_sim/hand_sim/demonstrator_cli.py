"""`hand-demonstrator`: render the demonstrator's Kinect frames to files, without ROS.

  hand-demonstrator render --grasp lateral --out DIR     colour and depth PNGs + truth
  hand-demonstrator grasps                               the grasps and where they come from

`render` writes, per frame k: rgb_k.png (8-bit colour), depth_k.png (16-bit, depth in mm,
0 = no value: what a Kinect driver gives, readable by OpenCV's IMREAD_ANYDEPTH),
depth_vis_k.png (the depth coloured for people: near red, far blue, no value black), and
one ground_truth.json (intrinsics, joint names, marker names and colours; per frame the
time, joint angles and the 22 marker points in the camera optical frame).
"""

from __future__ import annotations

from hand_sim.gl_preflight import require_gl_library

require_gl_library("hand-demonstrator")  # before mujoco is imported below

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from hand_sim.demonstrator import DEFAULT_DISTANCE, Demonstrator  # noqa: E402
from hand_sim.demonstrator_scene import MARKER_COLOURS, marker_finger  # noqa: E402
from hand_sim.grasp_trajectories import ALIASES, GRASPS  # noqa: E402
from hand_sim.kinect import KinectDepthNoise, KinectUnavailable  # noqa: E402


def depth_preview(depth_mm: np.ndarray, near: float = 650.0, far: float = 1000.0) -> np.ndarray:
    """uint16 mm -> RGB uint8: turbo colour map from near (red) to far (blue), 0 black."""
    from matplotlib import colormaps

    scaled = np.clip((far - depth_mm.astype(np.float32)) / (far - near), 0.0, 1.0)
    rgb = (colormaps["turbo"](scaled)[..., :3] * 255).astype(np.uint8)
    rgb[depth_mm == 0] = 0
    return rgb


def cmd_render(args: argparse.Namespace) -> int:
    from PIL import Image

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    noise = KinectDepthNoise(enabled=not args.exact_depth)
    with Demonstrator(args.grasp, args.distance, args.speed, loop=False, drift=args.drift,
                      seed=args.seed, noise=noise) as demo:
        duration = demo.trajectory.period if args.duration is None else args.duration
        count = max(1, int(round(duration * args.fps)) + 1)
        truth = {"grasp": args.grasp, "distance_m": args.distance,
                 "frame_id": "camera_rgb_optical_frame",
                 "K": demo.intrinsics.K.tolist(), "width": demo.intrinsics.width,
                 "height": demo.intrinsics.height, "joint_names": demo.hand.joint_names,
                 "marker_names": demo.marker_names,
                 "marker_colours": {n: MARKER_COLOURS[marker_finger(n)]
                                    for n in demo.marker_names},
                 "frames": []}
        for k in range(count):
            t = k / args.fps
            f = demo.frame(t)
            Image.fromarray(f.rgb).save(out / f"rgb_{k:04d}.png")
            Image.fromarray(f.depth_mm).save(out / f"depth_{k:04d}.png")
            Image.fromarray(depth_preview(f.depth_mm)).save(out / f"depth_vis_{k:04d}.png")
            truth["frames"].append({"index": k, "t": t,
                                    "joint_positions": f.joint_positions.tolist(),
                                    "markers": f.markers.tolist()})
        (out / "ground_truth.json").write_text(json.dumps(truth, indent=1))
    print(f"wrote {count} frames of '{args.grasp}' to {out}/ (rgb_*.png, depth_*.png in mm, "
          f"depth_vis_*.png, ground_truth.json)")
    return 0


def cmd_grasps(args: argparse.Namespace) -> int:
    for name, grasp in GRASPS.items():
        print(f"{name:12s} {grasp.source}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hand-demonstrator", description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("render", help="write colour and depth PNG frames of one grasp",
                       description="Render one grasp (played once, then held) as a Kinect "
                       "v1 sees it; MUJOCO_GL=egl (default) needs no GPU or display.")
    p.add_argument("--grasp", default="cylindrical", choices=[*GRASPS, *ALIASES],
                   help="what the hand does (the names of `hand grasp`; prehensile = power)")
    p.add_argument("--out", required=True, help="output folder (created)")
    p.add_argument("--fps", type=float, default=5.0, help="frames per second of trajectory "
                   "time (default 5)")
    p.add_argument("--duration", type=float, default=None,
                   help="seconds of trajectory (default: the whole grasp, until it holds)")
    p.add_argument("--distance", type=float, default=DEFAULT_DISTANCE,
                   help="camera to palm centre, m (default 0.75, seed 003's 70-80 cm)")
    p.add_argument("--speed", type=float, default=1.0, help="trajectory speed factor")
    p.add_argument("--drift", type=float, default=0.0, help="hand wander amplitude, m")
    p.add_argument("--seed", type=int, default=0, help="depth noise seed")
    p.add_argument("--exact-depth", action="store_true", help="no depth noise model")
    p.set_defaults(func=cmd_render)
    p = sub.add_parser("grasps", help="list the grasps and their sources")
    p.set_defaults(func=cmd_grasps)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if getattr(args, "fps", 1.0) <= 0:
        print("hand-demonstrator: error: --fps must be > 0", file=sys.stderr)
        return 2
    try:
        return args.func(args)
    except (ValueError, KinectUnavailable) as exc:
        print(f"hand-demonstrator: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
