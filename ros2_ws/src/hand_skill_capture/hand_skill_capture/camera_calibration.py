"""Camera calibration for the capture (seed 003 section 5: "intrinsic and extrinsic
parameters ... and additional parameters of Kinect depth-disparity model", identified in
two steps: first the camera, then the depth model).

Step 1, intrinsics: OpenCV's chessboard detector and `calibrateCamera` (pinhole, k1 k2 p1 p2
k3). Step 2, depth: the Kinect measures disparity, which is affine in inverse depth, so a
biased sensor is corrected in that space: 1/z_true = a / z_measured + b, fitted by least
squares on images of planes at known distances (Herrera, Kannala and Heikkila's
depth-disparity model, reduced to its affine part). Results go to one YAML file the
capture node reads.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import yaml


class CalibrationError(ValueError):
    """The images cannot calibrate the camera (too few boards found, bad planes...)."""


@dataclass
class DepthModel:
    """1/z_true = a / z_measured + b (z in m); identity by default."""

    a: float = 1.0
    b: float = 0.0

    def correct(self, depth_m: np.ndarray) -> np.ndarray:
        """Corrected depth, m; 0 (no return) stays 0."""
        z = np.asarray(depth_m, dtype=float)
        valid = z > 0
        inv = np.where(valid, self.a / np.where(valid, z, 1.0) + self.b, 0.0)
        return np.where(valid & (inv > 0), 1.0 / np.where(inv > 0, inv, 1.0), 0.0)


@dataclass
class CameraCalibration:
    width: int
    height: int
    camera_matrix: np.ndarray  # (3, 3)
    distortion: np.ndarray  # (5,) k1 k2 p1 p2 k3
    rms: float = float("nan")  # reprojection error of the chessboard corners, px
    depth: DepthModel = field(default_factory=DepthModel)

    def to_yaml(self, path: str | Path) -> None:
        doc = {"image_width": int(self.width), "image_height": int(self.height),
               "camera_matrix": np.asarray(self.camera_matrix, float).round(6).tolist(),
               "distortion_coefficients": np.asarray(self.distortion, float).round(8).tolist(),
               "reprojection_rms_px": float(self.rms),
               "depth_model": {"kind": "inverse_affine", "a": float(self.depth.a),
                               "b": float(self.depth.b)}}
        Path(path).write_text("# hand-capture calibrate: camera intrinsics and Kinect depth "
                              "model (1/z = a/z_measured + b)\n" + yaml.safe_dump(doc, sort_keys=False))

    @classmethod
    def from_yaml(cls, path: str | Path) -> CameraCalibration:
        try:
            doc = yaml.safe_load(Path(path).read_text())
            k = np.array(doc["camera_matrix"], float).reshape(3, 3)
            d = np.array(doc.get("distortion_coefficients", [0.0] * 5), float).ravel()
            depth = doc.get("depth_model") or {}
            return cls(int(doc["image_width"]), int(doc["image_height"]), k, d,
                       float(doc.get("reprojection_rms_px", float("nan"))),
                       DepthModel(float(depth.get("a", 1.0)), float(depth.get("b", 0.0))))
        except (OSError, KeyError, TypeError, ValueError, yaml.YAMLError) as exc:
            raise CalibrationError(f"{path}: not a camera calibration file ({exc})") from exc


def board_points(pattern: tuple[int, int], square: float) -> np.ndarray:
    """Inner-corner coordinates of a chessboard in its own plane (z = 0), m."""
    cols, rows = pattern
    grid = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square
    return np.c_[grid, np.zeros(len(grid))].astype(np.float32)


def find_corners(image: np.ndarray, pattern: tuple[int, int]) -> np.ndarray | None:
    """Sub-pixel inner corners of the chessboard, or None when it is not found."""
    gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    gray = np.ascontiguousarray(gray, dtype=np.uint8)
    found, corners = cv2.findChessboardCorners(
        gray, pattern, flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
    if not found:
        return None
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4)
    return cv2.cornerSubPix(gray, corners, (5, 5), (-1, -1), criteria)


def calibrate_intrinsics(images: list[np.ndarray], pattern: tuple[int, int], square: float,
                         min_views: int = 5) -> tuple[CameraCalibration, list[int]]:
    """Intrinsics from chessboard views; also returns which images were used."""
    if not images:
        raise CalibrationError("no images")
    h, w = images[0].shape[:2]
    obj = board_points(pattern, square)
    object_points, image_points, used = [], [], []
    for i, img in enumerate(images):
        if img.shape[:2] != (h, w):
            raise CalibrationError(f"image {i} is {img.shape[1]}x{img.shape[0]}, expected {w}x{h}")
        corners = find_corners(img, pattern)
        if corners is not None:
            object_points.append(obj)
            image_points.append(corners)
            used.append(i)
    if len(used) < min_views:
        raise CalibrationError(f"chessboard {pattern[0]}x{pattern[1]} found in {len(used)} of "
                               f"{len(images)} images; need at least {min_views}")
    rms, k, d, _, _ = cv2.calibrateCamera(object_points, image_points, (w, h), None, None)
    return CameraCalibration(w, h, k, d.ravel()[:5], float(rms)), used


def fit_depth_model(measured: list[np.ndarray], true_depth: list[np.ndarray | float],
                    max_residual: float = 0.05) -> DepthModel:
    """Fit 1/z_true = a / z_meas + b from depth images (m) of planes of known depth.

    `true_depth` per image: a scalar (a fronto-parallel plane at that distance) or a
    per-pixel array (a plane posed by its chessboard). Pixels without a return (0) are
    ignored; one robust pass drops pixels whose corrected depth is off by more than
    `max_residual` m (edges, other objects).
    """
    xs, ys = [], []
    for z_m, z_t in zip(measured, true_depth):
        z_m = np.asarray(z_m, dtype=float)
        z_t = np.broadcast_to(np.asarray(z_t, dtype=float), z_m.shape)
        ok = (z_m > 0) & (z_t > 0) & np.isfinite(z_m) & np.isfinite(z_t)
        xs.append(1.0 / z_m[ok])
        ys.append(1.0 / z_t[ok])
    x, y = np.concatenate(xs), np.concatenate(ys)
    if x.size < 100 or np.ptp(x) < 1e-3:
        raise CalibrationError("depth model: need planes at two or more distinct distances")
    model = DepthModel(*np.polyfit(x, y, 1))
    residual = np.abs(1.0 / np.maximum(model.a * x + model.b, 1e-6) - 1.0 / y)
    keep = residual < max_residual
    if keep.sum() > 100:
        model = DepthModel(*np.polyfit(x[keep], y[keep], 1))
    return DepthModel(float(model.a), float(model.b))
