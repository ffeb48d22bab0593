"""`hand-capture`: tools around the capture (camera calibration, ...)."""

from __future__ import annotations

import argparse
import glob
import sys
from pathlib import Path

import numpy as np

_EPILOG = """examples:
  hand-capture calibrate --images 'calib/*.png' --pattern 8x6 --square 0.03 \\
      --plane depth_060.png=0.60 --plane depth_090.png=0.90 --out camera.yaml
  ros2 run hand_skill_capture capture_node --ros-args -p calibration_file:=camera.yaml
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
        value = -1.0
    if not sep or value <= 0:
        raise argparse.ArgumentTypeError(f"expected DEPTH_IMAGE=DISTANCE_M, got {text!r}")
    return path, value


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

    from .camera_calibration import CalibrationError, calibrate_intrinsics, fit_depth_model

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
    if args.plane:
        depths = []
        for f, _ in args.plane:
            d = cv2.imread(f, cv2.IMREAD_UNCHANGED)
            if d is None or d.dtype != np.uint16 or d.ndim != 2:
                raise CalibrationError(f"{f}: expected a 16-bit single-channel depth PNG (mm)")
            depths.append(d.astype(float) / 1000.0)
        cal.depth = fit_depth_model(depths, [z for _, z in args.plane])
        print(f"depth model: 1/z = {cal.depth.a:.5f}/z_measured + {cal.depth.b:.5f} (1/m)")
    cal.to_yaml(args.out)
    print(f"wrote {args.out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    from .camera_calibration import CalibrationError
    try:
        if args.command == "calibrate":
            return _calibrate(args)
    except (CalibrationError, OSError) as exc:
        print(f"hand-capture {args.command}: {exc}", file=sys.stderr)
        return 2
    return 2


if __name__ == "__main__":
    sys.exit(main())
