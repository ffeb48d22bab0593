"""`hand-capture`: tools around the capture (camera calibration, ...)."""

from __future__ import annotations

import argparse
import glob
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

_EPILOG = """examples:
  hand-capture calibrate --images 'calib/*.png' --pattern 8x6 --square 0.03 \\
      --plane depth_060.png=0.60 --plane depth_090.png=0.90 --out camera.yaml
  ros2 run hand_skill_capture capture_node --ros-args -p calibration_file:=camera.yaml
  hand-capture save --name cylindrical --duration 5      # while capture_node retargets
  ros2 run hand_skill_capture grasp_player_node --ros-args -p grasp:=cylindrical
"""


def _pattern(text: str) -> tuple[int, int]:
    try:
        cols, rows = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected COLSxROWS inner corners, e.g. 8x6, got {text!r}")
    if cols < 2 or rows < 2:
        raise argparse.ArgumentTypeError("a chessboard needs at least 2x2 inner corners")
    return cols, rows


def _plane(text: str) -> tuple[str, float]:
    path, sep, dist = text.rpartition("=")
    try:
        value = float(dist)
    except ValueError:
        value = float("nan")
    if not sep or not path or not np.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected DEPTH_IMAGE=DISTANCE_M, got {text!r}")
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r}: the distance must be > 0 (m)")
    return path, value


def _grasp_name(text: str) -> str:
    from .grasp_library import check_name
    try:
        return check_name(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="hand-capture", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Tools for capturing human grasps with an RGB-D camera (seed 003, "
                    "section 5).", epilog=_EPILOG)
    sub = p.add_subparsers(dest="command", required=True)
    c = sub.add_parser(
        "calibrate", formatter_class=argparse.RawDescriptionHelpFormatter,
        help="camera intrinsics from chessboard images, and the depth correction",
        description="Step 1: intrinsics (pinhole + k1 k2 p1 p2 k3) from images of a "
                    "chessboard in several poses (OpenCV). Step 2 (optional): the Kinect "
                    "depth-disparity correction 1/z = a/z_measured + b, from 16-bit depth "
                    "images (mm) of a flat wall at known distances. Writes one YAML file "
                    "that capture_node reads (parameter calibration_file).", epilog=_EPILOG)
    c.add_argument("--images", required=True,
                   help="colour or grey images of the board: a directory or a glob pattern")
    c.add_argument("--pattern", type=_pattern, required=True,
                   help="inner corners COLSxROWS (a board of 9x7 squares has 8x6)")
    c.add_argument("--square", type=float, required=True, help="square side, m")
    c.add_argument("--plane", type=_plane, action="append", default=[],
                   metavar="DEPTH_IMAGE=DISTANCE_M",
                   help="a depth image (16UC1 PNG, mm) of a wall facing the camera at this "
                        "distance; give two or more to fit the depth model")
    c.add_argument("--out", required=True, help="output YAML")
    c.add_argument("--force", action="store_true",
                   help="write the file even when the sanity checks fail (reprojection RMS "
                        "> 1 px, fx/fy far from 1, absurd distortion, a depth wall that is "
                        "tilted, not flat or whose distance is swapped with another's); "
                        "capture_node still refuses values out of physical range")
    s = sub.add_parser(
        "save", formatter_class=argparse.RawDescriptionHelpFormatter,
        help="record a captured grasp (human joints and robot targets) into the library",
        description="Listens to <namespace>/capture/human_joint_states and "
                    "<namespace>/joint_targets (run capture_node with retarget:=true) for "
                    "--duration seconds, pairs each target with the joint states of its frame "
                    "(the last one published before it) and writes <library>/<name>.yaml; "
                    "grasp_player_node plays it back.", epilog=_EPILOG)
    s.add_argument("--name", required=True, type=_grasp_name,
                   help="grasp name (letters, digits, _ and -), the file <library>/<name>.yaml")
    s.add_argument("--out", default="", metavar="PATH",
                   help="write the grasp to this .yaml path instead of the library")
    s.add_argument("--duration", type=float, default=5.0, help="seconds to record")
    s.add_argument("--namespace", default="/hand", help="the capture node's namespace")
    s.add_argument("--library", default="", help="directory (default $HAND_GRASP_LIBRARY or "
                   "~/.local/share/hand_skill_capture/grasps)")
    s.add_argument("--wait", type=float, default=10.0,
                   help="seconds to wait for the first message before giving up")
    return p


def _images(spec: str) -> list[Path]:
    path = Path(spec)
    if path.is_dir():
        files = sorted(f for f in path.iterdir() if f.suffix.lower() in (".png", ".jpg", ".jpeg",
                                                                          ".bmp", ".tif", ".tiff"))
    else:
        files = sorted(Path(f) for f in glob.glob(spec))
    return files


def _calibrate(args: argparse.Namespace) -> int:
    import cv2

    from .camera_calibration import (
        CalibrationError, calibrate_intrinsics, depth_model_problems, fit_depth_model, fit_plane,
        intrinsics_problems, plane_problems)

    if args.square <= 0:
        raise CalibrationError("--square must be > 0 (m)")
    files = _images(args.images)
    if not files:
        raise CalibrationError(f"no images match {args.images!r}")
    images = []
    for f in files:
        img = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise CalibrationError(f"{f}: not an image OpenCV can read")
        images.append(img)
    cal, used = calibrate_intrinsics(images, args.pattern, args.square)
    print(f"chessboard found in {len(used)} of {len(files)} images; reprojection RMS "
          f"{cal.rms:.3f} px")
    k = cal.camera_matrix
    print(f"fx {k[0, 0]:.2f} fy {k[1, 1]:.2f} cx {k[0, 2]:.2f} cy {k[1, 2]:.2f} px; "
          f"distortion {np.round(cal.distortion, 5).tolist()}")
    problems = intrinsics_problems(cal)
    if args.plane:
        depths, fits = [], []
        names = [f for f, _ in args.plane]
        for f, _ in args.plane:
            d = cv2.imread(f, cv2.IMREAD_UNCHANGED)
            if d is None or d.dtype != np.uint16 or d.ndim != 2:
                raise CalibrationError(f"{f}: expected a 16-bit single-channel depth PNG (mm)")
            depths.append(d.astype(float) / 1000.0)
            fits.append(fit_plane(depths[-1], k, (cal.width, cal.height)))
            print(f"plane {f}: given {dict(args.plane)[f]:g} m, measured "
                  f"{fits[-1].distance:.3f} m, tilt {fits[-1].tilt_deg:.1f} deg, fit residual "
                  f"{1000 * fits[-1].rms:.1f} mm RMS ({100 * fits[-1].inliers:.0f} % of pixels)")
        problems += plane_problems(fits, [z for _, z in args.plane], names)
        cal.depth = fit_depth_model(depths, [z for _, z in args.plane])
        print(f"depth model: 1/z = {cal.depth.a:.5f}/z_measured + {cal.depth.b:.5f} (1/m)")
        problems += depth_model_problems(cal.depth)
    if problems:
        for p in problems:
            print(f"hand-capture calibrate: {'WARNING' if args.force else 'error'}: {p}",
                  file=sys.stderr)
        if not args.force:
            raise CalibrationError(f"{len(problems)} sanity check(s) failed, {args.out} not "
                                   "written (--force writes it anyway)")
    cal.to_yaml(args.out)
    print(f"wrote {args.out}")
    return 0


def pair_targets_with_joints(human: list[tuple], robot: list[tuple]
                             ) -> list[tuple[tuple, tuple]]:
    """Each joint_targets message with the human_joint_states of the same frame.

    capture_node publishes a frame's joint states, then (when the tracking is confident)
    its targets, back to back from one thread; the targets carry stamp 0 ("start on
    arrival"), so they cannot be matched by stamp. A targets message belongs to the last
    joint states its writer sent before it: ordered by the writers' source timestamps
    (one clock, one process), else by arrival. Each joint state is used at most once and
    the image stamps of the kept ones must increase (a restarted capture's old frames
    are dropped).
    """
    use_source = all(h[0] > 0 for h in human) and all(r[0] > 0 for r in robot)
    order = (lambda e: (e[0], e[1])) if use_source else (lambda e: e[1])
    events = sorted([(order(h), 0, h) for h in human] + [(order(r), 1, r) for r in robot],
                    key=lambda e: (e[0], e[1]))
    pairs: list[tuple[tuple, tuple]] = []
    last: tuple | None = None
    for _, kind, entry in events:
        if kind == 0:
            last = entry
        elif last is not None:
            if not pairs or last[2] > pairs[-1][0][2]:
                pairs.append((last, entry))
            last = None
    return pairs


def _spin_until(node: Any, done: Callable[[], bool], timeout: float) -> bool:
    """Spin `node` until `done()` holds or `timeout` seconds pass; whether it held."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    deadline = time.monotonic() + timeout
    while not done() and time.monotonic() < deadline:
        if not node.context.ok():  # SIGINT: rclpy's handler shut the context down
            raise ExternalShutdownException()
        rclpy.spin_once(node, timeout_sec=min(0.05, max(deadline - time.monotonic(), 0.0)))
    return done()


def _save(args: argparse.Namespace) -> int:
    from .grasp_library import GraspRecording, check_name, library_dir

    if args.duration <= 0:
        raise ValueError("--duration must be > 0 s")
    name = check_name(args.name)
    path = (Path(args.out) if args.out
            else Path(args.library or library_dir()) / f"{name}.yaml")
    ns = "/" + args.namespace.strip("/")
    # (writer's source timestamp ns, arrival index, stamp s or None, names, positions)
    human: list[tuple[int, int, float, list[str], list[float]]] = []
    robot: list[tuple[int, int, float, list[str], list[float]]] = []
    arrivals = iter(range(1 << 62))

    # rclpy passes a second argument, the MessageInfo dict, to a two-argument callback
    def on_human(m: Any, info: dict) -> None:
        human.append((int(info.get("source_timestamp", 0) or 0), next(arrivals),
                      m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec,
                      list(m.name), list(m.position)))

    def on_robot(m: Any, info: dict) -> None:
        if m.points:
            robot.append((int(info.get("source_timestamp", 0) or 0), next(arrivals), 0.0,
                          list(m.joint_names), list(m.points[0].positions)))

    from hand_runtime.loopback import apply_loopback_default

    apply_loopback_default()  # before rclpy creates the DDS participant
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory

    rclpy.init(args=[])
    node = rclpy.create_node("grasp_recorder")
    try:
        node.create_subscription(JointState, f"{ns}/capture/human_joint_states", on_human, 50)
        node.create_subscription(JointTrajectory, f"{ns}/joint_targets", on_robot, 50)
        if not _spin_until(node, lambda: bool(robot), args.wait):
            raise ValueError(f"nothing on {ns}/joint_targets within {args.wait:g} s: is "
                             "capture_node running with retarget:=true?")
        print(f"recording '{args.name}' for {args.duration:g} s ...", flush=True)
        end = time.monotonic() + args.duration
        _spin_until(node, lambda: time.monotonic() > end, args.duration + 1)
    except (KeyboardInterrupt, ExternalShutdownException):
        print(f"hand-capture save: interrupted, {path} not written", file=sys.stderr)
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    pairs = pair_targets_with_joints(human, robot)
    if len(pairs) < 2:
        raise ValueError(f"only {len(pairs)} frames had both human joints and robot targets")
    t0 = pairs[0][0][2]
    rec = GraspRecording(args.name, [h[2] - t0 for h, _ in pairs], pairs[0][0][3],
                         [h[4] for h, _ in pairs], pairs[0][1][3], [r[4] for _, r in pairs])
    rec.save(path)
    print(f"wrote {path}: {len(pairs)} samples over {rec.duration:.2f} s")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    from .camera_calibration import CalibrationError
    try:
        if args.command == "calibrate":
            return _calibrate(args)
        if args.command == "save":
            return _save(args)
    except (CalibrationError, OSError, ValueError) as exc:
        print(f"hand-capture {args.command}: {exc}", file=sys.stderr)
        return 2
    return 2


if __name__ == "__main__":
    sys.exit(main())
