"""Generated files are current, compile, and the URDF agrees with the MJCF."""

import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hand_description import PRESETS, load_hand, load_parameters
from hand_description.generate import GENERATED_DIR, render


@pytest.mark.parametrize("preset", PRESETS)
def test_generated_files_are_not_stale(preset):
    for name, text in render(load_parameters(preset)).items():
        path = GENERATED_DIR / preset / name
        assert path.read_text() == text, f"{path} is stale: run 'hand-description generate'"


@pytest.mark.parametrize("preset", PRESETS)
def test_scene_has_table_lights_and_kinect(preset):
    hand = load_hand(preset)
    scene = hand.make_model(scene=True)
    cam = mujoco.mj_name2id(scene, mujoco.mjtObj.mjOBJ_CAMERA, "kinect")
    assert cam >= 0 and scene.nlight >= 1
    assert mujoco.mj_name2id(scene, mujoco.mjtObj.mjOBJ_GEOM, "table") >= 0
    assert scene.vis.quality.offsamples == 0 and scene.vis.quality.shadowsize == 0
    data = mujoco.MjData(scene)
    mujoco.mj_forward(scene, data)
    target = data.xpos[mujoco.mj_name2id(scene, mujoco.mjtObj.mjOBJ_BODY, "palm")]
    assert 0.65 < np.linalg.norm(data.cam_xpos[cam] - target) < 0.85  # seed 003: 70-80 cm
    forward = -data.cam_xmat[cam].reshape(3, 3)[:, 2]
    to_hand = (target - data.cam_xpos[cam]) / np.linalg.norm(target - data.cam_xpos[cam])
    assert forward @ to_hand > 0.98
    assert scene.opt.timestep == 0.001 and scene.opt.gravity[2] < 0
    assert data.ncon == 0  # nothing touches at rest


def _urdf(path):
    root = ET.parse(path).getroot()
    joints = {}
    for j in root.findall("joint"):
        origin = j.find("origin")
        joints[j.get("name")] = {
            "type": j.get("type"), "parent": j.find("parent").get("link"),
            "child": j.find("child").get("link"),
            "xyz": np.array(origin.get("xyz").split(), float),
            "rpy": np.array(origin.get("rpy", "0 0 0").split(), float),
            "axis": (np.array(j.find("axis").get("xyz").split(), float)
                     if j.find("axis") is not None else None),
            "limit": (float(j.find("limit").get("lower")), float(j.find("limit").get("upper")))
            if j.find("limit") is not None else None}
    return joints




def _chain_point(joints, q, link, point=np.zeros(3)):
    by_child = {j["child"]: (name, j) for name, j in joints.items()}
    p = np.asarray(point, float)
    while link in by_child:
        name, j = by_child[link]
        if j["type"] == "revolute":
            p = Rotation.from_rotvec(j["axis"] * q.get(name, 0.0)).as_matrix() @ p
        p = j["xyz"] + Rotation.from_euler("xyz", j["rpy"]).as_matrix() @ p
        link = j["parent"]
    return p


@pytest.mark.parametrize("preset", PRESETS)
def test_urdf_matches_mjcf(preset):
    hand = load_hand(preset)
    joints = _urdf(hand.urdf_path)
    revolute = [n for n, j in joints.items() if j["type"] == "revolute"]
    assert sorted(revolute) == sorted(hand.joint_names)
    model = hand.make_model()
    for name, (lo, hi) in zip(hand.joint_names, hand.joint_limits):
        assert joints[name]["limit"] == pytest.approx((lo, hi))
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        body = model.jnt_bodyid[jid]
        assert joints[name]["child"] == model.body(body).name
        assert joints[name]["xyz"] == pytest.approx(model.body_pos[body], abs=1e-9)
        assert joints[name]["axis"] == pytest.approx(model.jnt_axis[jid], abs=1e-6)
    # tip frames agree at random postures: same link lengths and frames in both files
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = rng.uniform(*hand.joint_limits.T)
        tips = hand.tip_positions(q)
        qd = dict(zip(hand.joint_names, q))
        for tip, expected in zip(hand.tip_site_names, tips):
            assert _chain_point(joints, qd, tip) == pytest.approx(expected, abs=1e-6)


@pytest.mark.parametrize("preset", PRESETS)
def test_link_lengths_in_both_files(preset):
    p = load_parameters(preset)
    hand = load_hand(preset)
    joints = _urdf(hand.urdf_path)
    for f in p.fingers:
        links = list(f.links)
        for a, b in zip(links, links[1:]):
            mid = next(n for n, j in joints.items() if j["child"] == f"{f.name}_{b}")
            assert np.linalg.norm(joints[mid]["xyz"]) == pytest.approx(f.links[a])
        tip = joints[f"{f.name}_tip_joint"]
        assert np.linalg.norm(tip["xyz"]) == pytest.approx(f.links[links[-1]])
