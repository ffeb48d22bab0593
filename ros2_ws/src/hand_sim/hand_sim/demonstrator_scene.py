"""The demonstrator's scene: the human22 hand held up in front of a Kinect, composed with MjSpec.

hand_description's generated human22 model is included unchanged; this module only adds
what the camera needs around it: skin and sleeve colours, one visual-only sphere geom on
each of the 22 marker sites (coloured per finger so a tracker can tell fingers apart), the
held object, a textured wall, a table, lights and the Kinect camera.

World frame: z up; the camera looks along +y at the palm, which faces it (-y); fingers
point up (+z); the thumb is on the image's right (a right hand, palm to the camera).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.ndimage import zoom

from hand_description import HandModel
from hand_description.marker_colours import MARKER_COLOURS

# Skin (orange, hue ~25 deg) sits between red and yellow on purpose: a naive hue
# threshold has to cope with it.
SKIN_RGBA = (0.87, 0.66, 0.53, 1.0)
SLEEVE_RGBA = (0.16, 0.20, 0.30, 1.0)
MARKER_GROUP = 2  # geom group of the marker spheres (visible, never collide)
STATIC_GROUP = 3  # geom group of the scenery that never moves (rendered once per pose)
# Marker balls, m: 10 mm across, as hand motion-capture markers are (chosen); larger ones
# touch each other on the short distal phalanges and merge into one blob in the image.
MARKER_RADIUS = 0.005
HAND_YAW_DEG = 30.0   # about the vertical: the thumb side turned toward the camera
HAND_TILT_DEG = 45.0  # fingertips leaning toward the camera: it looks down on the back


def marker_finger(marker: str) -> str:
    """'marker_index_pip' -> 'index'; 'marker_wrist_ulnar' -> 'wrist'."""
    return marker.removeprefix("marker_").split("_", 1)[0]


@dataclass(frozen=True)
class HeldObject:
    """A rigid object fixed in the palm frame while it is held (a kinematic demonstrator).

    shape: 'sphere' (size = (r,)), 'cylinder' (r, half-length), 'box' (half-sizes);
    pos/quat in the palm body frame (hand_description: +x to the fingers, +z palm normal).
    """

    name: str
    shape: str
    size: tuple[float, ...]
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    rgba: tuple[float, float, float, float] = (0.85, 0.35, 0.20, 1.0)


_GEOM = {"sphere": mujoco.mjtGeom.mjGEOM_SPHERE, "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
         "box": mujoco.mjtGeom.mjGEOM_BOX}


def _wall_texture(width: int = 512, height: int = 256, seed: int = 3) -> np.ndarray:
    """A plaster wall with low-frequency blotches and a few coloured posters (distractors
    near the marker hues), RGB uint8. Seeded: every run renders the same room."""
    rng = np.random.default_rng(seed)
    coarse = rng.normal(0.0, 1.0, (height // 16 + 1, width // 16 + 1))
    blotch = zoom(coarse, 16, order=3)[:height, :width]
    grain = rng.normal(0.0, 1.0, (height, width))
    base = np.array([0.78, 0.75, 0.68])
    img = base * (1.0 + 0.05 * blotch + 0.04 * grain)[..., None]
    for (u0, v0, u1, v1), rgb in [((40, 40, 120, 150), (0.55, 0.70, 0.35)),     # olive green
                                  ((300, 60, 380, 120), (0.85, 0.75, 0.30)),    # ochre
                                  ((420, 150, 470, 230), (0.30, 0.45, 0.75)),   # blue-grey
                                  ((180, 170, 260, 210), (0.70, 0.45, 0.35))]:  # skin-like
        img[v0:v1, u0:u1] = np.array(rgb) * (1.0 + 0.03 * grain[v0:v1, u0:u1])[..., None]
    return (np.clip(img, 0, 1) * 255).astype(np.uint8)


def wear_markers_on_the_back(spec: mujoco.MjSpec, names: list[str]) -> None:
    """Move the marker sites `names` of a human22 spec to where a subject wears them
    (`_on_the_back`), balls of MARKER_RADIUS."""
    palm_half = float(spec.geom("palm_geom").size[2])
    for name in names:
        site = spec.site(name)
        site.pos = _on_the_back(site, name, palm_half)
        site.size = [MARKER_RADIUS, 0.0, 0.0]


def _on_the_back(site: mujoco._specs.MjsSite, name: str, palm_half: float) -> list[float]:
    """Where a subject wears marker `name`: a ball glued on the back (dorsal skin) of the
    hand over its joint, its nail or its wrist, not half sunk into the finger.

    hand_description puts each point on the palm-side skin (z = +link radius over the
    joint centre). Capture markers are worn on the back of the hand: there they stay on the
    skin through a whole grasp and face the camera behind the hand (on the palm side a
    grasped object and the curled fingers cover them)."""
    x, y, z = (float(v) for v in site.pos)
    r = MARKER_RADIUS
    if marker_finger(name) == "wrist":
        # the back of the palm at its wrist edge (z = +half thickness is the palm side)
        return [x + r, y, -(z + r)]
    if name.endswith("_mcp") and not name.startswith("marker_thumb"):
        # over the knuckle, which stands as high as the back of the palm (a ball at the
        # finger's own radius would sink into the palm's edge and show only half)
        return [x, y, -(max(z, palm_half) + r)]
    if name.endswith("_tip"):
        # on the nail, half the fingertip's rounding (its radius z) short of the tip
        return [x - 0.5 * z, y, -(z + r)]
    return [x, y, -(z + r)]


def _palm_pose(hand: HandModel, distance: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forearm position and orientation in the world, and the camera position, so that the
    palm centre is `distance` from the camera and faces it."""
    upright = np.array([[0.0, 1.0, 0.0],    # columns: forearm x -> world +z (fingers up),
                        [0.0, 0.0, 1.0],    # forearm y -> world +x,
                        [1.0, 0.0, 0.0]])   # forearm z (palm normal) -> world +y: the
    # back of the hand faces the camera (where the markers are worn)
    # Seen a little from the side and from below, as a hand held up in front of a sensor
    # on a table usually is (chosen): flexed fingers then do not point straight at it.
    yaw, tilt = np.radians(HAND_YAW_DEG), np.radians(HAND_TILT_DEG)
    rz = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    rx = np.array([[1, 0, 0], [0, np.cos(tilt), -np.sin(tilt)], [0, np.sin(tilt), np.cos(tilt)]])
    rot = rz @ rx @ upright
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.reshape(-1))
    forearm_pos = np.array([0.0, 0.0, 1.0])  # wrist 1 m above the floor, seated height
    palm = forearm_pos + rot @ hand.palm_center
    camera = palm + np.array([0.0, -distance, 0.0])
    return forearm_pos, quat, camera


def build_scene(hand: HandModel, held: HeldObject | None, distance: float, fovy_deg: float,
                width: int, height: int) -> mujoco.MjModel:
    """The compiled scene: hand, markers, object, wall, table, lights, camera 'kinect'."""
    spec = mujoco.MjSpec.from_file(str(hand.mjcf_path))
    spec.visual.quality.offsamples = 0   # measured: multisampling and shadows cost 5-8x
    spec.visual.quality.shadowsize = 0   # on Mesa's llvmpipe
    spec.visual.quality.numslices = 20   # facets: the CPU rasteriser's cost grows with them;
    spec.visual.quality.numstacks = 12   # 20 x 12 keeps every surface within ~1 mm of true
    spec.visual.global_.offwidth = width
    spec.visual.global_.offheight = height
    spec.visual.headlight.ambient = [0.25, 0.25, 0.25]
    spec.visual.headlight.diffuse = [0.25, 0.25, 0.25]
    spec.visual.headlight.specular = [0.0, 0.0, 0.0]
    spec.visual.map.znear = 0.01  # fractions of the model extent: depth precision at 0.5 m
    spec.visual.map.zfar = 50.0

    skin = spec.add_material(name="skin", rgba=list(SKIN_RGBA), specular=0.25, shininess=0.3)
    sleeve = spec.add_material(name="sleeve", rgba=list(SLEEVE_RGBA), specular=0.05)
    for geom in spec.geoms:  # a geom's own rgba would override its material's
        mat = sleeve if geom.name == "forearm_geom" else skin
        geom.material, geom.rgba = mat.name, mat.rgba
    for site in spec.sites:  # the sites stay as the ground truth, drawn by the geoms below
        site.group = 5
    wear_markers_on_the_back(spec, hand.marker_names)
    for name in hand.marker_names:
        site = spec.site(name)
        finger = marker_finger(name)
        mat = spec.add_material(name=f"{name}_mat", rgba=[*MARKER_COLOURS[finger], 1.0],
                                specular=0.1, emission=0.15)
        site.parent.add_geom(name=f"{name}_geom", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                      size=[float(site.size[0]), 0, 0], pos=list(site.pos), material=mat.name,
                      contype=0, conaffinity=0, group=MARKER_GROUP, density=0.0)

    forearm_pos, forearm_quat, camera = _palm_pose(hand, distance)
    forearm = spec.body("forearm")
    forearm.pos, forearm.quat = list(forearm_pos), list(forearm_quat)

    if held is not None:
        if held.shape not in _GEOM:
            raise ValueError(f"held object shape must be one of {', '.join(_GEOM)}")
        size = list(held.size) + [0.0] * (3 - len(held.size))
        spec.add_material(name="object", rgba=list(held.rgba), specular=0.4, shininess=0.5)
        spec.body("palm").add_geom(name=held.name, type=_GEOM[held.shape], size=size,
                                   pos=list(held.pos), quat=list(held.quat), material="object",
                                   contype=0, conaffinity=0, group=1, density=0.0)

    wall_rgb = _wall_texture()
    tex = spec.add_texture(name="wall", type=mujoco.mjtTexture.mjTEXTURE_2D,
                           width=wall_rgb.shape[1], height=wall_rgb.shape[0], nchannel=3)
    tex.data = wall_rgb.tobytes()
    spec.add_material(name="wall", textures=["", "wall"], texrepeat=[1, 1], texuniform=False,
                      specular=0.0)
    spec.add_texture(name="wood", type=mujoco.mjtTexture.mjTEXTURE_2D,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=256, height=256,
                     rgb1=[0.50, 0.36, 0.24], rgb2=[0.46, 0.33, 0.22],
                     mark=mujoco.mjtMark.mjMARK_RANDOM, random=0.15, markrgb=[0.35, 0.25, 0.15])
    spec.add_material(name="table", textures=["", "wood"], texrepeat=[6, 6], specular=0.2)
    world = spec.worldbody
    wall_y = camera[1] + distance + 0.60
    world.add_geom(name="wall", group=STATIC_GROUP, type=mujoco.mjtGeom.mjGEOM_BOX,
                   size=[1.6, 0.01, 1.0],
                   pos=[0.0, wall_y, 1.0], material="wall", contype=0, conaffinity=0)
    world.add_geom(name="table", group=STATIC_GROUP, type=mujoco.mjtGeom.mjGEOM_BOX,
                   size=[0.8, 0.35, 0.02],
                   pos=[0.0, wall_y - 0.40, 0.62], material="table", contype=0, conaffinity=0)
    world.add_geom(name="floor", group=STATIC_GROUP, type=mujoco.mjtGeom.mjGEOM_PLANE,
                   size=[3, 3, 0.1],
                   rgba=[0.35, 0.33, 0.32, 1], contype=0, conaffinity=0)
    world.add_light(name="key", pos=[-0.6, camera[1] + 0.1, 1.9], dir=[0.45, 0.55, -0.7],
                    type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, diffuse=[0.65, 0.62, 0.58],
                    specular=[0.3, 0.3, 0.3], castshadow=False)
    world.add_light(name="fill", pos=[0.8, camera[1], 1.2], dir=[-0.6, 0.7, -0.2],
                    type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, diffuse=[0.22, 0.24, 0.28],
                    specular=[0.0, 0.0, 0.0], castshadow=False)
    # MuJoCo cameras look along their -z with +y up; columns: image right = world +x,
    # image up = world +z, camera z = world -y (it looks along +y, at the palm).
    cam_quat = np.zeros(4)
    mujoco.mju_mat2Quat(cam_quat, np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]).reshape(-1))
    world.add_camera(name="kinect", pos=list(camera), quat=list(cam_quat), fovy=fovy_deg)
    return spec.compile()
