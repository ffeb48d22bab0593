"""Retargeting onto the Pupin hand: the mapping, its limits, its config errors."""

import numpy as np
import pytest
import yaml

from hand_description import load_hand
from hand_skill_capture.capture_pipeline import JOINT_NAMES
from hand_skill_capture.retarget import Retargeter, default_config_path

PUPIN = load_hand("pupin")


@pytest.fixture(scope="module")
def retarget():
    return Retargeter.from_yaml()


def human(**angles):
    q = np.zeros(len(JOINT_NAMES))
    for k, v in angles.items():
        q[JOINT_NAMES.index(k)] = v
    return q


def test_default_config_is_this_packages_own_file():
    # Read from hand_skill_capture's own share directory, never from another package's.
    assert default_config_path().parent.name == "config"
    assert default_config_path().parent.parent.name == "hand_skill_capture"


def test_robot_order_and_finger_by_finger(retarget):
    assert retarget.joint_names == PUPIN.joint_names and len(retarget.joint_names) == 23
    out = retarget(human(index_mcp=0.8, middle_pip=1.0, ring_dip=0.5, little_abd=0.2,
                         wrist_pitch=0.3)).positions
    j = PUPIN.joint_names.index
    assert out[j("index_mcp")] == pytest.approx(0.8)
    assert out[j("middle_pip")] == pytest.approx(1.0)
    assert out[j("ring_dip")] == pytest.approx(0.5 * 0.6)  # the config's DIP scale
    assert out[j("little_abd")] == pytest.approx(0.2)
    assert out[j("wrist_pitch")] == pytest.approx(0.3)
    assert out[j("index_pip")] == 0.0  # nothing leaks across joints


def test_thumb_opposition_drives_the_side_swing(retarget):
    out = retarget(human(thumb_abd=0.6, thumb_ip=0.8)).positions
    j = PUPIN.joint_names.index
    assert out[j("thumb_abd")] == pytest.approx(0.95 * 0.6)
    assert out[j("thumb_pip")] == pytest.approx(0.7 * 0.8)
    assert out[j("thumb_dip")] == pytest.approx(0.5 * 0.8)


def test_never_past_a_robot_limit(retarget):
    rng = np.random.default_rng(0)
    lo, hi = PUPIN.joint_limits.T
    for _ in range(200):
        res = retarget(rng.uniform(-4, 4, len(JOINT_NAMES)))
        assert np.all(res.positions >= lo) and np.all(res.positions <= hi)
    res = retarget(human(index_abd=-0.2, index_pip=3.0))
    assert set(res.clamped) >= {"index_abd", "index_pip"}
    assert res.positions[PUPIN.joint_names.index("index_pip")] == pytest.approx(hi[6])


def test_nan_input_is_safe(retarget):
    res = retarget(np.full(len(JOINT_NAMES), np.nan))
    assert np.all(np.isfinite(res.positions))


def test_per_joint_calibration_from_yaml(tmp_path):
    doc = yaml.safe_load(default_config_path().read_text())
    doc["joints"]["index_mcp"] = {"human": "index_mcp", "scale": 0.5, "offset": 0.1}
    (tmp_path / "r.yaml").write_text(yaml.safe_dump(doc))
    out = Retargeter.from_yaml(tmp_path / "r.yaml")(human(index_mcp=1.0)).positions
    assert out[PUPIN.joint_names.index("index_mcp")] == pytest.approx(0.6)


@pytest.mark.parametrize("joints, match", [
    ({"index_knuckle": {"human": "index_mcp"}}, "not joints of"),
    ({"index_mcp": {"human": "index_knuckle"}}, "must be one of"),
    ({"index_mcp": {"human": "index_mcp", "scale": "big"}}, "numbers"),
    ({"index_mcp": {"human": "index_mcp", "scale": float("nan")}}, "finite"),
])
def test_bad_config_is_refused(joints, match):
    with pytest.raises(ValueError, match=match):
        Retargeter({"robot": "pupin", "joints": joints})
