"""Presets load, have the fixed joint names and the seed lengths; bad files fail clearly."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from hand_description import PRESETS, HandParameterError, load_hand, load_parameters
from hand_description.parameters import PRESET_DIR

FINGERS = ["thumb", "index", "middle", "ring", "little"]
FJ = ["abd", "mcp", "pip", "dip"]
PUPIN_JOINTS = [f"{f}_{j}" for f in FINGERS for j in FJ] + ["forearm_roll", "wrist_yaw",
                                                            "wrist_pitch"]


@pytest.mark.parametrize("preset,count", [("pupin", 23), ("dexterous17", 17), ("human22", 22)])
def test_preset_joint_counts(preset, count):
    hand = load_hand(preset)
    assert hand.name == preset
    assert len(hand.joint_names) == count == hand.joint_limits.shape[0]
    assert hand.finger_names == FINGERS
    assert np.all(hand.joint_limits[:, 1] > hand.joint_limits[:, 0])


def test_presets_constant():
    assert set(PRESETS) == {"pupin", "dexterous17", "human22"}


def test_pupin_names_in_design_order():
    hand = load_hand("pupin")
    assert hand.joint_names == PUPIN_JOINTS
    assert hand.tendon_names == [f"{n}_tendon" for n in PUPIN_JOINTS[:20]]
    assert hand.servo_names == [f"{n}_servo" for n in PUPIN_JOINTS]
    model = hand.make_model()
    import mujoco
    assert [model.actuator(i).name for i in range(model.nu)] == hand.servo_names
    assert [model.tendon(i).name for i in range(model.ntendon)] == hand.tendon_names
    assert set(PUPIN_JOINTS) <= {model.joint(i).name for i in range(model.njnt)}
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "forearm") == 1


def test_pupin_constants_from_seeds():
    hand = load_hand("pupin")
    assert hand.spring_stiffness == pytest.approx(3.30 * 9.80665 / 0.01, rel=1e-4)  # seed 003
    assert hand.servo_speed == 5.00 and hand.servo_torque == 0.89  # seed 003 Table 1
    assert hand.pulley_friction == 0.14 and hand.joint_friction == 0.1  # seeds 003, 001
    assert hand.rated_tension == 89.0
    assert hand.rated_tension == pytest.approx(hand.servo_torque / hand.drum_radius)
    assert hand.max_tendon_tension == hand.rated_tension  # one tendon limit
    assert hand.drum_radius == 0.010


def test_pupin_lengths_from_seed_003():
    p = load_parameters("pupin")
    index = next(f for f in p.fingers if f.name == "index")
    assert index.links == pytest.approx({"proximal": 0.0434, "middle": 0.0271, "distal": 0.0242})
    assert index.base_pos[0] == pytest.approx(0.0899)  # metacarpal 8.99 cm
    for f in p.fingers:
        assert list(f.links.values()) == pytest.approx([f.scale * v for v in index.links.values()])
        assert [j.key for j in f.joints] == FJ


def test_dexterous17_phalanx_table():
    p = load_parameters("dexterous17")
    table = {"thumb": [44.8, 30.2, 22.4]} | {f: [34.8, 23.5, 17.4] for f in FINGERS[1:]}
    for f in p.fingers:
        assert np.array(list(f.links.values())) * 1e3 == pytest.approx(table[f.name])
    assert p.density == 2700.0 and p.tendons is None
    assert p.joint_names[:4] == [f"thumb_{j}" for j in FJ] and p.joint_names[-1] == "wrist_pitch"


def test_human22_structure_and_markers():
    hand = load_hand("human22")
    assert hand.joint_names[:3] == ["thumb_abd", "thumb_mcp", "thumb_ip"]
    assert hand.joint_names[-3:] == ["forearm_roll", "wrist_yaw", "wrist_pitch"]
    assert hand.parameters.density == 1300.0
    markers = hand.marker_names
    assert len(markers) == 22
    assert sum(m.endswith("_tip") for m in markers) == 5
    assert sum("wrist" in m for m in markers) == 3
    pts = hand.site_positions(np.zeros(22), markers)
    assert pts.shape == (22, 3) and np.all(np.isfinite(pts))
    assert hand.n_tendons == 0 and hand.P(np.zeros(22)).shape == (22, 0)


def _write_broken(tmp_path: Path, edit) -> Path:
    doc = yaml.safe_load((PRESET_DIR / "pupin.yaml").read_text())
    edit(doc)
    path = tmp_path / "broken.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize("edit,field,expected", [
    (lambda d: d["tendons"].pop("spring_stiffness"), "tendons.spring_stiffness", "missing"),
    (lambda d: d["reference_finger"].update(middle=-0.02), "reference_finger.middle", "positive"),
    (lambda d: d["fingers"].update(pinky=d["fingers"]["little"]), "fingers.pinky", "finger name"),
    (lambda d: d["joint_defaults"]["mcp"].update(upper=-1.0), "upper", "greater than lower"),
    (lambda d: d.update(actuation="hydraulic"), "actuation", "'tendon' or 'direct'"),
])
def test_bad_parameter_files(tmp_path, edit, field, expected):
    path = _write_broken(tmp_path, edit)
    with pytest.raises(HandParameterError) as err:
        load_parameters(path)
    msg = str(err.value)
    assert str(path) in msg and field in msg and expected in msg
    assert isinstance(err.value, ValueError)


def test_unknown_preset_name():
    with pytest.raises(HandParameterError, match="pupin"):
        load_parameters("no_such_hand")


def test_custom_yaml_file(tmp_path):
    doc = yaml.safe_load((PRESET_DIR / "pupin.yaml").read_text())
    doc["name"] = "pupin_long"
    doc["fingers"]["index"]["scale"] = 1.2
    path = tmp_path / "long.yaml"
    path.write_text(yaml.safe_dump(doc))
    hand = load_hand(path)
    assert hand.name == "pupin_long" and len(hand.joint_names) == 23
    tip = hand.tip_positions(np.zeros(23))[1]
    knuckle = np.array([0.0899, -0.0285, 0.0])
    assert np.linalg.norm(tip - knuckle) == pytest.approx(1.2 * (0.0434 + 0.0271 + 0.0242))


def test_a_second_tension_limit_is_refused(tmp_path):
    # rated_tension is the one tendon limit; the old max_tension (30 N) disagreed with it
    path = _write_broken(tmp_path, lambda d: d["tendons"].update(max_tension=30.0))
    with pytest.raises(HandParameterError, match="rated_tension"):
        load_parameters(path)


def test_urdf_effort_is_the_rated_tension_over_the_pulley():
    import xml.etree.ElementTree as ET
    hand = load_hand("pupin")
    params = load_parameters("pupin")
    efforts = {j.get("name"): float(j.find("limit").get("effort"))
               for j in ET.parse(hand.urdf_path).getroot().iter("joint")
               if j.find("limit") is not None}
    joint = params.fingers[0].joints[1]
    assert efforts[joint.name] == pytest.approx(hand.rated_tension * joint.pulley_radius,
                                                rel=1e-3)
