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
            cal = cls(int(doc["image_width"]), int(doc["image_height"]), k, d,
                      float(doc.get("reprojection_rms_px", float("nan"))),
                      DepthModel(float(depth.get("a", 1.0)), float(depth.get("b", 0.0))))
        except (OSError, KeyError, TypeError, ValueError, AttributeError, yaml.YAMLError) as exc:
            raise CalibrationError(f"{path}: not a camera calibration file ({exc})") from exc
        return cal

    @classmethod
    def from_yaml_checked(cls, path: str | Path) -> CameraCalibration:
        """`from_yaml`, refusing values out of physical range (what capture_node loads)."""
        cal = cls.from_yaml(path)
        problems = calibration_problems(cal, check_rms=False)
        if problems:
            raise CalibrationError(f"{path}: refused, out of physical range: "
                                   + "; ".join(problems))
        return cal


# Sanity limits. A calibration outside them is refused (by `hand-capture calibrate` unless
# --force; by capture_node always, for the physical ones): wrong square size, a blurred
# or mislabelled board and swapped planes all give a file that "works" but places every
# marker wrongly.
MAX_RMS_PX = 1.0  # chessboard reprojection; a good calibration is well under 0.5 px
MAX_ASPECT_DEVIATION = 0.1  # |fx/fy - 1|: square pixels on every RGB-D camera we know
MAX_DISTORTION = (1.0, 2.0, 0.05, 0.05, 5.0)  # |k1| |k2| |p1| |p2| |k3| (Kinect: ~0.2)
MAX_PLANE_TILT_DEG = 10.0  # a wall "facing the camera"
MAX_DEPTH_CORRECTION = 0.25  # |z_corrected / z_measured - 1| over 0.4 .. 4 m


def intrinsics_problems(cal: CameraCalibration, check_rms: bool = True) -> list[str]:
    """What is physically implausible in these intrinsics (empty: nothing)."""
    out = []
    k, d = np.asarray(cal.camera_matrix, float), np.asarray(cal.distortion, float).ravel()
    if cal.width < 1 or cal.height < 1:
        return [f"image size {cal.width}x{cal.height} px"]
    if k.shape != (3, 3) or not np.isfinite(k).all() or not np.isfinite(d).all():
        return ["non-finite or malformed camera matrix / distortion"]
    fx, fy, cx, cy = k[0, 0], k[1, 1], k[0, 2], k[1, 2]
    if fx <= 0 or fy <= 0:
        return [f"focal lengths fx {fx:.1f}, fy {fy:.1f} px must be > 0"]
    if abs(fx / fy - 1) > MAX_ASPECT_DEVIATION:
        out.append(f"fx/fy = {fx / fy:.3f}, expected 1 +- {MAX_ASPECT_DEVIATION} (square "
                   "pixels): the board views or the pattern size are wrong")
    if not (0 < cx < cal.width and 0 < cy < cal.height):
        out.append(f"principal point ({cx:.1f}, {cy:.1f}) px outside the "
                   f"{cal.width}x{cal.height} image")
    names = ("k1", "k2", "p1", "p2", "k3")
    for name, value, limit in zip(names, np.r_[d, np.zeros(5)][:5], MAX_DISTORTION):
        if abs(value) > limit:
            out.append(f"distortion {name} = {value:.4g}, beyond +-{limit}: not a real lens "
                       "(too few or too similar board views)")
    if check_rms and np.isfinite(cal.rms) and cal.rms > MAX_RMS_PX:
        out.append(f"reprojection RMS {cal.rms:.2f} px > {MAX_RMS_PX} px: blurred images, "
                   "a wrong --pattern or a board that is not flat")
    return out


def depth_model_problems(model: DepthModel) -> list[str]:
    """A depth correction that no real sensor needs (empty: none)."""
    if not (np.isfinite(model.a) and np.isfinite(model.b)) or model.a <= 0:
        return [f"depth model a = {model.a}, b = {model.b}: a must be finite and > 0"]
    z = np.linspace(0.4, 4.0, 50)
    inv = model.a / z + model.b
    if np.any(inv <= 0):
        return [f"depth model 1/z = {model.a:.4f}/z_measured + {model.b:.4f} gives no depth "
                "(negative) within 0.4 .. 4 m"]
    change = np.max(np.abs(1.0 / (inv * z) - 1))
    if change > MAX_DEPTH_CORRECTION:
        return [f"depth model changes depths by up to {100 * change:.0f} % within 0.4 .. 4 m "
                f"(more than {100 * MAX_DEPTH_CORRECTION:.0f} %): wrong plane distances or "
                "wrong depth units"]
    return []


def calibration_problems(cal: CameraCalibration, check_rms: bool = True) -> list[str]:
    return intrinsics_problems(cal, check_rms) + depth_model_problems(cal.depth)


@dataclass
class PlaneFit:
    """A plane fitted to one depth image's points (camera frame)."""

    distance: float  # median depth of the inlier pixels, m
    tilt_deg: float  # angle between the plane's normal and the optical axis
    rms: float  # point-to-plane RMS of the inliers, m
    inliers: float  # fraction of the valid pixels within the robust band


def fit_plane(depth_m: np.ndarray, camera_matrix: np.ndarray, size: tuple[int, int]) -> PlaneFit:
    """Least-squares plane through the back-projected valid pixels (intrinsics scaled to
    the depth image when it is smaller than the colour image), one robust pass."""
    z = np.asarray(depth_m, dtype=float)
    h, w = z.shape
    k = np.asarray(camera_matrix, float).copy()
    k[0] *= w / size[0]
    k[1] *= h / size[1]
    v, u = np.nonzero((z > 0) & np.isfinite(z))
    if u.size < 100:
        raise CalibrationError(f"depth plane: only {u.size} pixels with a depth")
    zz = z[v, u]
    pts = np.c_[(u - k[0, 2]) * zz / k[0, 0], (v - k[1, 2]) * zz / k[1, 1], zz]
    keep = np.ones(len(pts), bool)
    for _ in range(2):
        centre = pts[keep].mean(axis=0)
        normal = np.linalg.svd(pts[keep] - centre, full_matrices=False)[2][-1]
        dist = (pts - centre) @ normal
        band = max(3.0 * 1.4826 * np.median(np.abs(dist[keep])), 0.003)
        keep = np.abs(dist) < band
    rms = float(np.sqrt(np.mean(dist[keep] ** 2)))
    tilt = float(np.degrees(np.arccos(min(1.0, abs(normal[2])))))
    return PlaneFit(float(np.median(zz[keep])), tilt, rms, float(keep.mean()))


def plane_problems(fits: list[PlaneFit], distances: list[float], names: list[str]) -> list[str]:
    """Walls that are not flat, not facing the camera, or whose given distances are in an
    order the measured depths contradict (two planes swapped)."""
    out = []
    for f, z, name in zip(fits, distances, names):
        # Kinect depth noise grows ~ z^2 (about 3 mm at 1 m)
        max_rms = 0.005 + 0.005 * z ** 2
        if f.tilt_deg > MAX_PLANE_TILT_DEG:
            out.append(f"{name}: the plane is tilted {f.tilt_deg:.1f} deg from facing the "
                       f"camera (> {MAX_PLANE_TILT_DEG:g}): its depth is not one distance")
        if f.rms > max_rms or f.inliers < 0.8:
            out.append(f"{name}: not a flat wall (plane fit residual {1000 * f.rms:.1f} mm, "
                       f"{100 * f.inliers:.0f} % of the pixels on it)")
    order = np.argsort(distances)
    for i, j in zip(order[:-1], order[1:]):
        if distances[i] < distances[j] and not fits[i].distance < fits[j].distance:
            out.append(f"{names[i]} (given {distances[i]:g} m, measured "
                       f"{fits[i].distance:.3f} m) and {names[j]} (given {distances[j]:g} m, "
                       f"measured {fits[j].distance:.3f} m): the given distances are in the "
                       "opposite order of the measured ones (swapped?)")
    return out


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
