"""A simulated Kinect v1: registered RGB + depth from MuJoCo's offscreen renderer, depth noise
that follows the sensor.

Rendering: one `mjr_render` pass per frame, colour and depth read back from the same
framebuffer (registered by construction). No GPU or display needed: `MUJOCO_GL=egl` runs
on Mesa's llvmpipe (the default here, whatever `import mujoco` chose); `osmesa` also works where libosmesa is
installed. A missing GL raises `KinectUnavailable` with what to install; it never falls
back silently.

Depth model (`KinectDepthNoise`), after K. Khoshelham and S. O. Elberink, "Accuracy and
Resolution of Kinect Depth Data for Indoor Mapping Applications", Sensors 12 (2012):

- depth comes from disparity, d = f b / Z (IR focal length f ~ 580 px, projector-camera
  baseline b ~ 7.5 cm), measured in steps of 1/8 px: the depth resolution is
  Z^2 / (f b) / 8 (about 1.6 mm at 0.75 m, 11 mm at 2 m, 7 cm at 5 m);
- random disparity error of fixed size, so the depth error grows with Z^2; the paper
  reports 4 cm standard deviation at 5 m, which (with the quantisation) gives the
  0.06 px disparity noise used here;
- range 0.5 m (nothing closer: 0) to 5 m.

Invalid pixels and edges, after C. V. Nguyen, S. Izadi and D. Lovell, "Modeling Kinect
Sensor Noise for Improved 3D Reconstruction and Tracking" (3DIMPVT 2012): depth edges
jitter sideways by about one pixel (lateral noise ~0.8 px), so silhouette pixels take
the depth of a neighbour or are lost; plus the projector's shadow: surfaces the IR
projector (beside the camera) cannot light have no depth, a band on one side of every
foreground object as wide as the disparity step between the two.
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass, field

import mujoco
import numpy as np

GL_BACKENDS = ("egl", "osmesa", "glfw")


class KinectUnavailable(OSError):
    """Offscreen OpenGL could not be started (a missing or broken system GL library, hence
    an OSError: nodes report it in one line and exit with code 2)."""


@dataclass(frozen=True)
class KinectIntrinsics:
    """Pinhole model of the colour camera (depth is registered to it). Kinect v1: 640x480,
    43 deg vertical field of view (Microsoft's specification: 57 x 43 deg)."""

    width: int = 640
    height: int = 480
    fovy_deg: float = 43.0

    @property
    def focal(self) -> float:
        """fx = fy, px (square pixels, as MuJoCo renders)."""
        return (self.height / 2.0) / float(np.tan(np.radians(self.fovy_deg) / 2.0))

    @property
    def K(self) -> np.ndarray:
        """3x3 camera matrix, ROS convention (pixel centres at integer coordinates)."""
        f = self.focal
        return np.array([[f, 0.0, self.width / 2.0 - 0.5],
                         [0.0, f, self.height / 2.0 - 0.5],
                         [0.0, 0.0, 1.0]])

    def project(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) points in the optical frame (x right, y down, z forward) -> (N, 2) u, v."""
        p = np.asarray(points, dtype=float)
        uvw = p @ self.K.T
        return uvw[:, :2] / uvw[:, 2:3]


@dataclass(frozen=True)
class KinectDepthNoise:
    """Depth error model of a Kinect v1 (sources in the module docstring). SI units."""

    ir_focal_px: float = 580.0        # Khoshelham & Elberink 2012
    baseline_m: float = 0.075         # Khoshelham & Elberink 2012
    disparity_step_px: float = 0.125  # 1/8 px disparity units (Khoshelham & Elberink)
    # sqrt(sigma^2 + step^2 / 12) = 0.0696 px: 4 cm at 5 m (Khoshelham & Elberink)
    disparity_sigma_px: float = 0.06
    near_m: float = 0.5               # Khoshelham & Elberink: 0.5-5 m
    far_m: float = 5.0
    edge_jump_m: float = 0.02         # a depth step beyond this between neighbours is an edge
    edge_drop: float = 0.3            # share of edge pixels lost (the rest jitter ~1 px)
    dropout: float = 0.001            # isolated lost pixels anywhere (speckle)
    projector_shadow: bool = True
    enabled: bool = True              # False: exact depth (still mm, 0 outside the range)

    def depth_step(self, z: np.ndarray | float) -> np.ndarray | float:
        """Depth quantisation step at depth z, m: Z^2 / (f b) * step."""
        return np.asarray(z) ** 2 / (self.ir_focal_px * self.baseline_m) * self.disparity_step_px

    def depth_sigma(self, z: np.ndarray | float) -> np.ndarray | float:
        """Standard deviation of the depth error at depth z, m (noise and quantisation)."""
        total = np.hypot(self.disparity_sigma_px, self.disparity_step_px / np.sqrt(12.0))
        return np.asarray(z) ** 2 / (self.ir_focal_px * self.baseline_m) * total


@dataclass
class _NoiseBank:
    """Pre-drawn standard normals read at a random offset per frame: drawing 300 k normals
    costs more than the rest of the depth model together."""

    rng: np.random.Generator
    size: int
    values: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.values = self.rng.standard_normal(4 * self.size, dtype=np.float32)

    def take(self) -> np.ndarray:
        start = int(self.rng.integers(0, len(self.values) - self.size))
        return self.values[start:start + self.size]


def apply_depth_noise(z: np.ndarray, noise: KinectDepthNoise, image_focal_px: float,
                      rng: np.random.Generator, bank: _NoiseBank | None = None) -> np.ndarray:
    """True depth (H, W) float m (0 or inf: nothing there) -> Kinect depth (H, W) uint16 mm,
    0 where the sensor gives no value."""
    z = np.asarray(z, dtype=np.float32)
    h, w = z.shape
    if not noise.enabled:
        inside = (z >= noise.near_m) & (z <= noise.far_m)
        return np.where(inside, np.rint(z * np.float32(1000.0)), 0).astype(np.uint16)
    fb = np.float32(noise.ir_focal_px * noise.baseline_m)
    with np.errstate(divide="ignore", invalid="ignore"):
        disp = fb / z  # inf (nothing hit) -> 0; 0 disparity means "no value" below
        disp[z >= noise.far_m] = 0.0
        if noise.projector_shadow:
            # Projector b to the right of the camera (seen from behind it, as on a Kinect
            # v1): a pixel u at depth Z is lit at projector column u - s(Z), s = f b / Z px.
            # It is in shadow if a pixel to its right is lit at a column left of it (that
            # pixel's surface is nearer, on the projector's ray). Empty pixels (s = 0)
            # never shadow anything.
            col = np.arange(w, dtype=np.float32) - disp * np.float32(image_focal_px
                                                                    / noise.ir_focal_px)
            right_min = np.minimum.accumulate(col[:, ::-1], axis=1)[:, ::-1]
            shadow = col[:, :-1] > right_min[:, 1:] + np.float32(0.5)
            disp[:, :-1][shadow] = 0.0
        # Edges: a depth step to a 4-neighbour beyond edge_jump_m (or to nothing).
        jump = np.float32(noise.edge_jump_m)
        dx = np.abs(np.diff(z, axis=1)) > jump  # finite next to inf: an edge; inf-inf: not
        dy = np.abs(np.diff(z, axis=0)) > jump
    edge = np.zeros((h, w), dtype=bool)
    edge[:, 1:] = dx
    edge[:, :-1] |= dx
    edge[1:, :] |= dy
    edge[:-1, :] |= dy
    ev, eu = np.nonzero(edge)
    keep = disp[ev, eu] > 0
    ev, eu = ev[keep], eu[keep]
    if len(ev):
        lost = rng.random(len(ev)) < noise.edge_drop
        disp[ev[lost], eu[lost]] = 0.0
        ev, eu = ev[~lost], eu[~lost]
        step = rng.integers(-1, 2, size=(2, len(ev)))  # lateral jitter: a neighbour's depth
        nv, nu = np.clip(ev + step[0], 0, h - 1), np.clip(eu + step[1], 0, w - 1)
        src = disp[nv, nu]
        disp[ev, eu] = np.where(src > 0, src, disp[ev, eu])
    normals = bank.take() if bank is not None else rng.standard_normal(h * w, dtype=np.float32)
    empty = disp == 0
    disp += np.float32(noise.disparity_sigma_px) * normals.reshape(h, w)
    measured = np.rint(disp * np.float32(1.0 / noise.disparity_step_px))  # 1/8 px units
    measured[empty] = 0.0
    n_drop = rng.binomial(h * w, noise.dropout)
    if n_drop:
        measured.reshape(-1)[rng.integers(0, h * w, n_drop)] = 0.0
    with np.errstate(divide="ignore"):
        depth_mm = np.float32(1000.0 / noise.disparity_step_px) * fb / measured
    inside = (depth_mm >= np.float32(noise.near_m * 1000.0)) & (
        depth_mm <= np.float32(noise.far_m * 1000.0))
    depth_mm += np.float32(0.5)  # round, not truncate, in the cast below
    return np.where(inside, depth_mm, np.float32(0.0)).astype(np.uint16)


class KinectRenderer:
    """Offscreen RGB + true depth of a MuJoCo camera, one render pass per frame.

    Use as a context manager or call close(): the GL context must be freed explicitly
    (OSMesa's destructor raises at interpreter exit otherwise).
    """

    def __init__(self, model: mujoco.MjModel, camera: str, intrinsics: KinectIntrinsics,
                 static_group: int | None = None) -> None:
        """static_group: geom group of scenery that never moves (wall, table). It is
        rendered once per camera pose and composited by depth under each frame's moving
        part: exact with shadows, reflections and multisampling off (a pixel's colour then
        depends on its own surface only; tested identical), and measured ~15 % cheaper."""
        self.model = model
        self.intrinsics = intrinsics
        self.camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if self.camera_id < 0:
            raise ValueError(f"model has no camera '{camera}'")
        w, h = intrinsics.width, intrinsics.height
        if w > model.vis.global_.offwidth or h > model.vis.global_.offheight:
            raise ValueError(f"{w}x{h} exceeds the model's offscreen buffer")
        if abs(float(model.cam_fovy[self.camera_id]) - intrinsics.fovy_deg) > 1e-6:
            raise ValueError("camera fovy and intrinsics disagree")
        self._ctx = None
        self._con = None
        # `import mujoco` already picked a GL module from MUJOCO_GL (glfw if unset, which
        # needs a display): pick ours explicitly, EGL unless told otherwise.
        backend = os.environ.get("MUJOCO_GL", "") or "egl"
        try:
            if backend not in GL_BACKENDS:
                raise RuntimeError(f"MUJOCO_GL must be one of {', '.join(GL_BACKENDS)}")
            self._ctx = importlib.import_module(f"mujoco.{backend}").GLContext(w, h)
            self._ctx.make_current()
            self._con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        except Exception as exc:  # the GL libraries raise many types; all mean the same
            self.close()
            raise KinectUnavailable(
                f"offscreen OpenGL failed (MUJOCO_GL={backend!r}): {exc}. The simulated "
                "Kinect renders with Mesa: install libegl1 and libegl-mesa0 (MUJOCO_GL=egl) "
                "or libosmesa6 (MUJOCO_GL=osmesa).") from exc
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        self._con.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._scene = mujoco.MjvScene(model, maxgeom=2000)
        self._option = mujoco.MjvOption()
        self._option.sitegroup[:] = 0  # sites are ground truth, not scenery
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._cam.fixedcamid = self.camera_id
        self._rect = mujoco.MjrRect(0, 0, w, h)
        self._rgb = np.empty((h, w, 3), dtype=np.uint8)
        self._depth = np.empty((h, w), dtype=np.float32)
        near = np.float32(model.vis.map.znear * model.stat.extent)
        far = np.float32(model.vis.map.zfar * model.stat.extent)
        # Reverse-Z perspective (MuJoCo with mjDEPTH_ZEROFAR): z = d / (buffer + c).
        c = -(far + near) / (far - near)
        d = -(np.float32(2.0) * far * near) / (far - near)
        self._c, self._d = np.float32(-0.5 * c - 0.5), np.float32(-0.5 * d)
        self.far = float(far)
        if static_group is not None:
            if model.vis.quality.shadowsize or model.vis.quality.offsamples:
                raise ValueError("static_group needs shadowsize=0 and offsamples=0")
            if not 0 <= static_group < mujoco.mjNGROUP:
                raise ValueError(f"static_group must be within 0..{mujoco.mjNGROUP - 1}")
        self.static_group = static_group
        self._background: tuple[np.ndarray, np.ndarray] | None = None
        self._background_pose: np.ndarray | None = None

    def _pass(self, data: mujoco.MjData, groups: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One render with these geom groups shown: (rgb, depth), top row first."""
        self._option.geomgroup[:] = groups
        mujoco.mjv_updateScene(self.model, data, self._option, None, self._cam,
                               mujoco.mjtCatBit.mjCAT_ALL, self._scene)
        mujoco.mjr_render(self._rect, self._scene, self._con)
        mujoco.mjr_readPixels(self._rgb, self._depth, self._rect, self._con)
        rgb = self._rgb[::-1].copy()  # GL's first row is the bottom one
        depth = self._d / (self._depth[::-1] + self._c)
        depth[depth >= np.float32(0.999) * self.far] = np.inf
        return rgb, depth

    def render(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(rgb (H, W, 3) uint8, depth (H, W) float32 m along the optical axis, inf where
        nothing was hit), top row first."""
        if self._con is None:
            raise RuntimeError("KinectRenderer is closed")
        self._ctx.make_current()
        shown = np.ones(mujoco.mjNGROUP, dtype=np.uint8)
        if self.static_group is None:
            return self._pass(data, shown)
        pose = np.concatenate([data.cam_xpos[self.camera_id], data.cam_xmat[self.camera_id]])
        if self._background is None or not np.array_equal(pose, self._background_pose):
            only_static = np.zeros(mujoco.mjNGROUP, dtype=np.uint8)
            only_static[self.static_group] = 1
            self._background = self._pass(data, only_static)
            self._background_pose = pose
        shown[self.static_group] = 0
        rgb, depth = self._pass(data, shown)
        bg_rgb, bg_depth = self._background
        behind = depth >= bg_depth
        np.copyto(rgb, bg_rgb, where=behind[..., None])
        np.copyto(depth, bg_depth, where=behind)
        return rgb, depth

    def close(self) -> None:
        if self._con is not None:
            self._con.free()
            self._con = None
        if self._ctx is not None:
            self._ctx.free()
            self._ctx = None

    def __enter__(self) -> KinectRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def camera_pose(model: mujoco.MjModel, data: mujoco.MjData,
                camera_id: int) -> tuple[np.ndarray, np.ndarray]:
    """World position and rotation (world <- optical frame) of a MuJoCo camera. The optical
    frame is ROS's (x right, y down, z forward); MuJoCo's camera looks along its -z, y up."""
    rot = data.cam_xmat[camera_id].reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])
    return data.cam_xpos[camera_id].copy(), rot


class SimulatedKinect:
    """Renderer + depth model: frames as a Kinect v1 driver would publish them."""

    def __init__(self, model: mujoco.MjModel, camera: str = "kinect",
                 intrinsics: KinectIntrinsics | None = None,
                 noise: KinectDepthNoise | None = None, seed: int = 0,
                 static_group: int | None = None) -> None:
        self.intrinsics = intrinsics or KinectIntrinsics(fovy_deg=float(
            model.cam_fovy[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)]))
        self.noise = noise or KinectDepthNoise()
        self.renderer = KinectRenderer(model, camera, self.intrinsics, static_group)
        self.rng = np.random.default_rng(seed)
        self._bank = _NoiseBank(self.rng, self.intrinsics.width * self.intrinsics.height)

    def capture(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rgb uint8, noisy depth uint16 mm, true depth float32 m)."""
        rgb, depth = self.renderer.render(data)
        noisy = apply_depth_noise(depth, self.noise, self.intrinsics.focal, self.rng, self._bank)
        return rgb, noisy, depth

    def close(self) -> None:
        self.renderer.close()

    def __enter__(self) -> SimulatedKinect:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
