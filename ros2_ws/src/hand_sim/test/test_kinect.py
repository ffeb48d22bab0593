"""The simulated Kinect against oracles it does not compute: MuJoCo's ray caster for depth
and intrinsics, the published Kinect v1 error figures, and the projector-shadow geometry."""

import ctypes.util
import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from hand_sim.kinect import (
    KinectDepthNoise, KinectIntrinsics, KinectRenderer, KinectUnavailable, SimulatedKinect,
    apply_depth_noise, camera_pose,
)

# Khoshelham & Elberink 2012 (Sensors 12:1437): IR focal ~580 px, baseline ~7.5 cm,
# disparity in 1/8 px, random error 4 cm at 5 m, range 0.5-5 m. Written out here, not
# read from KinectDepthNoise, so the test checks the model against the paper.
F_IR, BASELINE, STEP, SIGMA_AT_5M = 580.0, 0.075, 0.125, 0.04


def wall_scene(distance, yaw_deg=0.0, foreground=None):
    """A camera looking along +y at a wall `distance` away (optionally turned), and an
    optional plate (half-width, distance) in front of the wall's left half."""
    plate = ""
    if foreground:
        half, dist = foreground
        plate = (f'<geom type="box" size="{half} 0.005 0.5" pos="{-half} {dist + 0.005} 0" '
                 f'rgba="0.2 0.6 0.2 1"/>')
    xml = f"""
    <mujoco>
      <visual><quality offsamples="0" shadowsize="0"/><global offwidth="640" offheight="480"/>
        <map znear="0.01" zfar="50"/></visual>
      <worldbody>
        <light pos="0 -1 2" dir="0 1 -1" directional="true"/>
        <body pos="0 {distance} 0" euler="0 0 {yaw_deg}">
          <geom type="box" size="4 0.005 4" pos="0 0.005 0" rgba="0.7 0.7 0.6 1"/>
        </body>
        {plate}
        <camera name="kinect" pos="0 0 0" xyaxes="1 0 0 0 0 1" fovy="43"/>
      </worldbody>
    </mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def ray_depth(model, data, intrinsics, pixels):
    """Depth along the optical axis of the first surface each pixel's ray hits (mj_ray)."""
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "kinect")
    pos, rot = camera_pose(model, data, cam)
    k_inv = np.linalg.inv(intrinsics.K)
    out = []
    for u, v in pixels:
        ray = k_inv @ np.array([u, v, 1.0])  # z = 1: the distance along it is the depth
        norm = np.linalg.norm(ray)
        gid = np.array([-1], dtype=np.int32)
        dist = mujoco.mj_ray(model, data, pos, rot @ ray / norm, None, 1, -1, gid)
        out.append(dist / norm if dist >= 0 else np.inf)
    return np.array(out)


def test_paper_figures_are_the_model_defaults():
    noise = KinectDepthNoise()
    assert noise.depth_sigma(5.0) == pytest.approx(SIGMA_AT_5M, rel=0.05)
    # resolution: about 7 cm at 5 m in the paper's Fig. (Z^2 / (f b) / 8)
    assert noise.depth_step(5.0) == pytest.approx(25 / (F_IR * BASELINE) * STEP, rel=1e-6)
    assert noise.near_m == 0.5 and noise.far_m == 5.0


def test_rendered_depth_and_intrinsics_match_ray_casting():
    """The depth buffer, its linearisation and K agree with MuJoCo's ray caster, pixel by
    pixel, on a turned wall and on the demonstrator scene."""
    from hand_sim.demonstrator import Demonstrator

    intr = KinectIntrinsics()
    rng = np.random.default_rng(1)
    pixels = np.column_stack([rng.integers(0, 640, 60), rng.integers(0, 480, 60)])
    model, data = wall_scene(1.2, yaw_deg=25)
    with KinectRenderer(model, "kinect", intr) as renderer:
        _, depth = renderer.render(data)
    expected = ray_depth(model, data, intr, pixels)
    got = depth[pixels[:, 1], pixels[:, 0]]
    assert np.all(np.isfinite(expected))
    np.testing.assert_allclose(got, expected, atol=5e-4)
    assert np.ptp(expected) > 0.3  # the wall is turned: depths really differ

    with Demonstrator("cylindrical") as demo:
        demo.pose(2.5)
        _, depth = demo.kinect.renderer.render(demo.data)
        uv = np.array([(u, v) for u in range(200, 440, 7) for v in range(120, 420, 7)])
        expected = ray_depth(demo.model, demo.data, demo.intrinsics, uv)
    got = depth[uv[:, 1], uv[:, 0]]
    # away from silhouettes (where a 1/2 px offset changes the surface): the rendered
    # surfaces are polygons (MuJoCo's default 28 x 16 facets), mj_ray's are exact
    grid = expected.reshape(len(range(200, 440, 7)), -1)
    smooth = np.ones_like(grid, dtype=bool)
    smooth[1:-1, 1:-1] = (np.abs(np.diff(grid, axis=0))[:-1, 1:-1] < 0.01) & \
        (np.abs(np.diff(grid, axis=1))[1:-1, :-1] < 0.01)
    smooth = smooth.reshape(-1)
    assert smooth.sum() > 500
    err = np.abs(got[smooth] - expected[smooth])
    assert np.median(err) < 2e-4 and np.percentile(err, 99) < 1e-3 and err.max() < 3e-3


@pytest.mark.parametrize("distance", [0.75, 2.0])
def test_depth_error_statistics_follow_the_model(distance):
    """A turned wall at 0.75 m and 2 m: the error's spread is the paper's disparity error
    scaled by Z^2 / (f b); at 2 m the values sit on the 1/8 px disparity grid."""
    model, data = wall_scene(distance, yaw_deg=15)
    noise = KinectDepthNoise(edge_drop=0.0, dropout=0.0)
    with SimulatedKinect(model, noise=noise, seed=4) as kinect:
        errors, normalised, measured, truth = [], [], [], []
        for _ in range(4):
            _, depth_mm, true = kinect.capture(data)
            roi = (slice(140, 340), slice(220, 420))
            z, d = true[roi].astype(float), depth_mm[roi].astype(float) / 1000.0
            assert np.all(d > 0)
            # the paper's total (noise + quantisation) sigma, plus 1 mm output rounding
            sigma = z**2 / (F_IR * BASELINE) * np.hypot(0.06, STEP / np.sqrt(12))
            sigma = np.hypot(sigma, 0.001 / np.sqrt(12))
            errors.append(d - z)
            normalised.append((d - z) / sigma)
            measured.append(d)
            truth.append(z)
    e, n = np.concatenate(errors).ravel(), np.concatenate(normalised).ravel()
    assert abs(np.mean(e)) < 0.2 * np.std(e)
    assert np.std(n) == pytest.approx(1.0, abs=0.12)
    expected_sigma = distance**2 / (F_IR * BASELINE) * 0.0696
    assert np.std(e) == pytest.approx(expected_sigma, rel=0.2)
    if distance == 2.0:
        units = F_IR * BASELINE / np.concatenate(measured).ravel() / STEP
        assert np.mean(np.abs(units - np.rint(units)) < 0.1) > 0.99
        assert np.std(e) > 5.5 * 0.000945  # vs the 0.75 m figure: ~ (2 / 0.75)^2 = 7.1


def test_nothing_closer_than_the_near_limit_or_beyond_the_far_limit():
    for distance, valid in [(0.45, False), (0.6, True), (5.5, False)]:
        model, data = wall_scene(distance)
        with SimulatedKinect(model, seed=2) as kinect:
            _, depth_mm, _ = kinect.capture(data)
        share = np.mean(depth_mm[100:380, 100:540] > 0)
        assert share > 0.99 if valid else share == 0.0, (distance, share)


def test_projector_shadow_and_edge_noise():
    """A plate at 0.8 m before a wall at 1.5 m. The projector sits right of the camera, so
    the plate shadows the wall left of its left edge, in a band f b (1/Z_near - 1/Z_far)
    wide, and nothing right of its right edge."""
    intr = KinectIntrinsics()
    noise = KinectDepthNoise(dropout=0.0, edge_drop=0.0)
    model, data = wall_scene(1.5, foreground=(0.15, 0.8))  # plate x in [-0.3, 0]
    with SimulatedKinect(model, noise=noise, seed=3) as kinect:
        _, depth_mm, true = kinect.capture(data)
    plate = np.isclose(true[240], 0.8, atol=0.01)
    left_edge, right_edge = int(np.argmax(plate)), int(np.nonzero(plate)[0].max())
    assert abs(right_edge - 319.5) <= 1.5
    assert 60 < left_edge < 120
    assert np.mean(depth_mm[150:330, right_edge + 3:right_edge + 40] > 0) > 0.99
    expected = intr.focal * BASELINE * (1 / 0.8 - 1 / 1.5)
    widths = []
    for row in range(160, 320, 4):
        lit = np.nonzero(depth_mm[row, :left_edge - 2] > 0)[0]
        widths.append(left_edge - 1 - lit.max())
    assert np.median(widths) == pytest.approx(expected, abs=2.5)
    # Edge noise: along the right silhouette, depths jitter between plate and wall only.
    band = depth_mm[160:320, right_edge - 1:right_edge + 2].astype(float) / 1000
    assert (np.isclose(band, 0.8, atol=0.02) | np.isclose(band, 1.5, atol=0.06)).all()
    assert np.isclose(band, 1.5, atol=0.06).any() and np.isclose(band, 0.8, atol=0.02).any()


def test_edge_pixels_are_sometimes_lost():
    model, data = wall_scene(1.5, foreground=(0.15, 0.8))
    with SimulatedKinect(model, noise=KinectDepthNoise(dropout=0.0), seed=5) as kinect:
        _, depth_mm, true = kinect.capture(data)
    right = int(np.nonzero(np.isclose(true[240], 0.8, atol=0.01))[0].max())  # plate's edge
    lost = np.mean(depth_mm[100:380, right:right + 2] == 0)  # the two pixels of the step
    assert 0.15 < lost < 0.45  # edge_drop: 0.3 of the edge pixels
    assert not (depth_mm[100:380, right - 40:right - 3] == 0).any()  # inside: none
    assert not (depth_mm[100:380, right + 4:right + 40] == 0).any()


def test_noise_off_gives_exact_millimetres():
    model, data = wall_scene(1.0, yaw_deg=20)
    with SimulatedKinect(model, noise=KinectDepthNoise(enabled=False)) as kinect:
        _, depth_mm, true = kinect.capture(data)
    np.testing.assert_array_equal(depth_mm, np.rint(true * 1000).astype(np.uint16))


def test_bad_gl_backend_is_a_clear_error(monkeypatch):
    model, _ = wall_scene(1.0)
    monkeypatch.setenv("MUJOCO_GL", "nonsense")
    with pytest.raises(KinectUnavailable, match="MUJOCO_GL must be one of"):
        KinectRenderer(model, "kinect", KinectIntrinsics())


@pytest.mark.skipif(ctypes.util.find_library("OSMesa") is not None,
                    reason="libOSMesa is installed here: osmesa would work")
def test_missing_gl_library_fails_in_one_line():
    env = dict(os.environ, MUJOCO_GL="osmesa")
    env.pop("PYOPENGL_PLATFORM", None)  # this process's EGL sets it
    proc = subprocess.run([sys.executable, "-m", "hand_sim.demonstrator_node"], env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert "needs libOSMesa, which is not installed" in proc.stderr
    assert "libosmesa6" in proc.stderr and "Traceback" not in proc.stderr


def test_failing_gl_context_fails_in_one_line():
    """EGL present but unusable (a device that does not exist): one line, exit code 2."""
    env = dict(os.environ, MUJOCO_GL="egl", MUJOCO_EGL_DEVICE_ID="99")
    env.pop("PYOPENGL_PLATFORM", None)
    proc = subprocess.run([sys.executable, "-m", "hand_sim.demonstrator_node"], env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert "offscreen OpenGL failed" in proc.stderr and "Traceback" not in proc.stderr


def test_apply_depth_noise_on_empty_image_is_all_invalid():
    z = np.full((480, 640), np.inf, dtype=np.float32)
    out = apply_depth_noise(z, KinectDepthNoise(), 609.0, np.random.default_rng(0))
    assert out.dtype == np.uint16 and not out.any()


def test_static_background_compositing_is_exact():
    """Scenery rendered once and composited by depth gives the very pixels of a full
    render, frame after frame, while the hand moves in front of it."""
    from hand_sim.demonstrator import Demonstrator

    with Demonstrator("precision", drift=0.1) as demo:
        renderer = demo.kinect.renderer
        assert renderer.static_group is not None
        for t in (0.0, 1.3, 2.7):
            demo.pose(t)
            rgb, depth = renderer.render(demo.data)
            renderer.static_group, group = None, renderer.static_group
            full_rgb, full_depth = renderer.render(demo.data)
            renderer.static_group = group
            np.testing.assert_array_equal(rgb, full_rgb)
            np.testing.assert_array_equal(depth, full_depth)
            assert np.isfinite(depth).mean() > 0.99  # the wall is in it
