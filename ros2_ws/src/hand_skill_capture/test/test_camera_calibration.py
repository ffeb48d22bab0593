"""Calibration against synthetic views: a known board seen through known intrinsics."""

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hand_skill_capture.camera_calibration import (
    CalibrationError, CameraCalibration, DepthModel, calibrate_intrinsics, calibration_problems,
    fit_depth_model, fit_plane, intrinsics_problems, plane_problems)

W, H = 640, 480
# the oracle: a Kinect-like colour camera with mild barrel distortion
K = np.array([[525.0, 0, 319.5], [0, 525.0, 239.5], [0, 0, 1]])
D = np.array([-0.12, 0.05, 0.0005, -0.0008, 0.0])
PATTERN, SQUARE = (8, 6), 0.03  # inner corners, m


def render_board(rvec: np.ndarray, tvec: np.ndarray, supersample: int = 2) -> np.ndarray:
    """The chessboard (with a white margin) as this camera sees it, grey uint8."""
    s = supersample
    u, v = np.meshgrid((np.arange(W * s) + 0.5) / s - 0.5, (np.arange(H * s) + 0.5) / s - 0.5)
    pix = np.stack([u.ravel(), v.ravel()], axis=1)[:, None, :].astype(np.float64)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 20, 1e-9)
    norm = cv2.undistortPointsIter(pix, K, D, None, None, criteria).reshape(-1, 2)
    r = Rotation.from_rotvec(rvec).as_matrix()
    hom = np.column_stack([r[:, 0], r[:, 1], tvec])
    board = np.linalg.solve(hom, np.c_[norm, np.ones(len(norm))].T)
    x, y = board[0] / board[2], board[1] / board[2]
    # board coordinates: corner (0,0) is the first inner corner
    i, j = np.floor(x / SQUARE + 1), np.floor(y / SQUARE + 1)
    inside = (i >= 0) & (i <= PATTERN[0]) & (j >= 0) & (j <= PATTERN[1])
    margin = (x > -2 * SQUARE) & (x < (PATTERN[0] + 1) * SQUARE) & (y > -2 * SQUARE) & (
        y < (PATTERN[1] + 1) * SQUARE)
    img = np.full(x.shape, 60.0)  # the room
    img[margin] = 230.0
    black = inside & ((i + j) % 2 == 0)
    img[black] = 20.0
    img = img.reshape(H * s, W * s)
    return cv2.resize(img, (W, H), interpolation=cv2.INTER_AREA).astype(np.uint8)


def views(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    out = []
    centre = np.array([(PATTERN[0] - 1) * SQUARE / 2, (PATTERN[1] - 1) * SQUARE / 2, 0])
    for _ in range(n):
        r = Rotation.from_euler("xyz", rng.uniform(-30, 30, 3), degrees=True)
        t = np.r_[rng.uniform(-0.08, 0.08, 2), rng.uniform(0.45, 0.8)] - r.apply(centre)
        out.append(render_board(r.as_rotvec(), t))
    return out


@pytest.fixture(scope="module")
def calibration():
    return calibrate_intrinsics(views(16), PATTERN, SQUARE)


def test_intrinsics_recovered(calibration):
    cal, used = calibration
    assert len(used) >= 14
    assert cal.rms < 0.3
    np.testing.assert_allclose(cal.camera_matrix[[0, 1], [0, 1]], K[[0, 1], [0, 1]], rtol=0.01)
    np.testing.assert_allclose(cal.camera_matrix[:2, 2], K[:2, 2], atol=3.0)
    assert cal.distortion[0] == pytest.approx(D[0], abs=0.03)
    # what matters: where a point lands; compare projections over the image
    pts = np.c_[np.random.default_rng(1).uniform(-0.25, 0.25, (200, 2)), np.full(200, 0.7)]
    want, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), K, D)
    got, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), cal.camera_matrix, cal.distortion)
    assert np.max(np.linalg.norm(want - got, axis=-1)) < 2.0  # ignoring k1 alone: ~13 px


def test_yaml_round_trip(calibration, tmp_path):
    cal, _ = calibration
    cal.depth = DepthModel(1.02, -0.03)
    cal.to_yaml(tmp_path / "cam.yaml")
    back = CameraCalibration.from_yaml(tmp_path / "cam.yaml")
    np.testing.assert_allclose(back.camera_matrix, cal.camera_matrix, atol=1e-5)
    assert back.depth.a == pytest.approx(1.02) and back.width == W


def test_too_few_boards_is_a_clear_error():
    blank = [np.full((H, W), 128, np.uint8)] * 6
    with pytest.raises(CalibrationError, match="found in 0 of 6"):
        calibrate_intrinsics(blank, PATTERN, SQUARE)


def test_bad_file_is_a_clear_error(tmp_path):
    (tmp_path / "x.yaml").write_text("just: text\n")
    with pytest.raises(CalibrationError, match="not a camera calibration"):
        CameraCalibration.from_yaml(tmp_path / "x.yaml")


def test_depth_model_from_known_planes():
    """A sensor with a disparity bias (1/z_meas = (1/z - b)/a) and noise, seen on planes at
    0.6 .. 1.2 m: the fitted model removes the bias."""
    rng = np.random.default_rng(2)
    a, b = 0.97, 0.025
    distances = [0.6, 0.75, 0.9, 1.05, 1.2]
    measured = []
    for z in distances:
        inv = (1 / z - b) / a + rng.normal(0, 0.002, (120, 160))
        zm = 1 / inv
        zm[rng.uniform(size=zm.shape) < 0.05] = 0.0  # holes
        measured.append(zm)
    model = fit_depth_model(measured, distances)
    assert model.a == pytest.approx(a, abs=0.01) and model.b == pytest.approx(b, abs=0.01)
    raw, fixed = [], []
    for zm, z in zip(measured, distances):
        ok = zm > 0
        raw.append(abs(np.median(zm[ok]) - z))
        fixed.append(abs(np.median(model.correct(zm)[ok]) - z))
    assert max(fixed) < 0.002 and max(raw) > 0.005 and np.mean(fixed) < 0.1 * np.mean(raw)
    assert model.correct(np.zeros(3)).tolist() == [0, 0, 0]


def test_depth_model_needs_two_distances():
    with pytest.raises(CalibrationError, match="two or more"):
        fit_depth_model([np.full((20, 20), 0.7)], [0.7])


def test_cli_calibrate_end_to_end(tmp_path):
    """`hand-capture calibrate` on image files, with two depth planes, in a real process."""
    import subprocess
    import sys
    for i, img in enumerate(views(8, seed=3)):
        cv2.imwrite(str(tmp_path / f"board_{i}.png"), img)
    planes = []
    for z in (0.6, 1.0):
        zm = 1 / ((1 / z - 0.02) / 0.98)
        cv2.imwrite(str(tmp_path / f"wall_{z}.png"), np.full((60, 80), round(zm * 1000), np.uint16))
        planes += ["--plane", f"{tmp_path}/wall_{z}.png={z}"]
    out = tmp_path / "camera.yaml"
    r = subprocess.run([sys.executable, "-m", "hand_skill_capture.cli", "calibrate", "--images",
                        str(tmp_path / "board_*.png"), "--pattern", "8x6", "--square", "0.03",
                        *planes, "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    cal = CameraCalibration.from_yaml(out)
    assert cal.camera_matrix[0, 0] == pytest.approx(525.0, rel=0.02)
    assert cal.depth.correct(np.array([1 / ((1 / 0.8 - 0.02) / 0.98)]))[0] == pytest.approx(0.8, abs=0.002)
    bad = subprocess.run([sys.executable, "-m", "hand_skill_capture.cli", "calibrate", "--images",
                          str(tmp_path / "none_*.png"), "--pattern", "8x6", "--square", "0.03",
                          "--out", str(out)], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "no images match" in bad.stderr

    def calibrate(*extra, out):
        return subprocess.run([sys.executable, "-m", "hand_skill_capture.cli", "calibrate",
                               "--images", str(tmp_path / "board_*.png"), "--pattern", "8x6",
                               "--square", "0.03", *extra, "--out", str(out)],
                              capture_output=True, text=True, timeout=120)

    # the two walls' distances swapped: refused, nothing written; --force writes it, loudly
    swapped = [f"{tmp_path}/wall_0.6.png=1.0", f"{tmp_path}/wall_1.0.png=0.6"]
    r = calibrate("--plane", swapped[0], "--plane", swapped[1], out=tmp_path / "swapped.yaml")
    assert r.returncode == 2 and "opposite order" in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert not (tmp_path / "swapped.yaml").exists()
    r = calibrate("--plane", swapped[0], "--plane", swapped[1], "--force",
                  out=tmp_path / "swapped.yaml")
    assert r.returncode == 0 and "WARNING" in r.stderr and (tmp_path / "swapped.yaml").exists()
    # a wall tilted 30 deg: one distance does not describe it
    cal = CameraCalibration.from_yaml(out)
    cv2.imwrite(str(tmp_path / "tilted.png"), np.round(1000 * wall_depth(
        cal.camera_matrix, 0.8, 30.0, (60, 80), (W, H))).astype(np.uint16))
    r = calibrate("--plane", f"{tmp_path}/wall_0.6.png=0.6", "--plane",
                  f"{tmp_path}/tilted.png=0.8", out=tmp_path / "tilted.yaml")
    assert r.returncode == 2 and "tilted" in r.stderr and "residual" in r.stdout, (r.stdout, r.stderr)
    assert not (tmp_path / "tilted.yaml").exists()
    r = calibrate("--plane", f"{tmp_path}/wall_0.6.png=0", out=tmp_path / "zero.yaml")
    assert r.returncode == 2 and "the distance must be > 0" in r.stderr


def wall_depth(k, distance, tilt_deg, shape, size):
    """Depth image (m) of a wall at `distance` along the optical axis, turned `tilt_deg`
    about the camera's vertical axis (analytic: the ray through each pixel meets the plane
    n . X = d, n = (sin t, 0, cos t))."""
    h, w = shape
    k = np.asarray(k, float).copy()
    k[0] *= w / size[0]
    k[1] *= h / size[1]
    u = np.arange(w)[None, :].repeat(h, 0)
    x = (u - k[0, 2]) / k[0, 0]
    t = np.radians(tilt_deg)
    d = distance * np.cos(t)
    return d / (np.sin(t) * x + np.cos(t))


def test_plane_fit_measures_tilt_and_flatness():
    rng = np.random.default_rng(4)
    flat = wall_depth(K, 0.8, 0.0, (120, 160), (W, H)) + rng.normal(0, 0.002, (120, 160))
    tilted = wall_depth(K, 0.8, 25.0, (120, 160), (W, H))
    step = wall_depth(K, 0.8, 0.0, (120, 160), (W, H))
    step[:, 80:] = 1.0  # half the view is another, farther wall
    f, t, s = (fit_plane(z, K, (W, H)) for z in (flat, tilted, step))
    assert f.tilt_deg < 1.0 and f.rms < 0.003 and f.distance == pytest.approx(0.8, abs=0.002)
    assert t.tilt_deg == pytest.approx(25.0, abs=0.5) and t.rms < 1e-3
    assert plane_problems([f], [0.8], ["flat"]) == []
    assert "tilted" in plane_problems([t], [0.8], ["t"])[0]
    assert any("not a flat wall" in p for p in plane_problems([s], [0.8], ["s"]))
    near = fit_plane(wall_depth(K, 0.6, 0.0, (120, 160), (W, H)), K, (W, H))
    assert plane_problems([near, f], [0.6, 0.8], ["a", "b"]) == []
    assert "swapped" in plane_problems([near, f], [0.8, 0.6], ["a", "b"])[0]


def test_implausible_intrinsics_and_depth_models_are_named(calibration):
    cal, _ = calibration
    assert calibration_problems(cal) == []

    def with_(k=None, d=None, rms=0.2, depth=DepthModel()):
        return CameraCalibration(W, H, K if k is None else k, D if d is None else d, rms, depth)

    squashed = K.copy()
    squashed[1, 1] = 1.4 * K[0, 0]
    assert "fx/fy" in intrinsics_problems(with_(k=squashed))[0]
    assert "k1" in intrinsics_problems(with_(d=np.array([4.0, 0, 0, 0, 0])))[0]
    assert "reprojection RMS" in intrinsics_problems(with_(rms=2.5))[0]
    assert intrinsics_problems(with_(rms=2.5), check_rms=False) == []
    off = K.copy()
    off[0, 2] = -50.0
    assert "principal point" in intrinsics_problems(with_(k=off))[0]
    assert "a must be" in calibration_problems(with_(depth=DepthModel(-1.0, 0.0)))[0]
    assert "changes depths" in calibration_problems(with_(depth=DepthModel(1.0, 0.5)))[0]
