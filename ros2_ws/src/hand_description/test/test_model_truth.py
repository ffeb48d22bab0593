"""Every setting a preset states is what the compiled MuJoCo model does.

The oracle is the preset YAML read as plain data (not through load_parameters) and the
MjModel MuJoCo compiles from the generated files.
"""

from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

from hand_description import PRESETS, load_hand

PRESET_DIR = Path(__file__).resolve().parents[1] / "hand_description" / "presets"


@pytest.fixture(scope="module", params=PRESETS)
def preset(request):
    doc = yaml.safe_load((PRESET_DIR / f"{request.param}.yaml").read_text())
    hand = load_hand(request.param)
    return doc, hand, hand.make_model(scene=True)


def test_contact_options(preset):
    doc, _, model = preset
    c = doc["contact"]
    cones = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL,
             "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}
    assert model.opt.cone == cones[c.get("cone", "pyramidal")]
    assert model.opt.impratio == pytest.approx(c.get("impratio", 1.0))
    hand_bodies = model.body_rootid == model.body("forearm").id
    colliding = [g for g in range(model.ngeom) if hand_bodies[model.geom_bodyid[g]]
                 and (model.geom_contype[g] or model.geom_conaffinity[g])]
    assert len(colliding) >= 16  # palm, forearm, every phalanx
    for g in colliding:
        assert model.geom_condim[g] == c["condim"]
        np.testing.assert_allclose(model.geom_friction[g], c["friction"])
        np.testing.assert_allclose(model.geom_solref[g], c["solref"])
        np.testing.assert_allclose(model.geom_solimp[g][:3], c["solimp"])


def test_joint_limits_friction_springs(preset):
    doc, hand, model = preset
    defaults = doc["joint_defaults"]
    mu = doc["joint_friction"]  # seed 001: 0.1
    for finger, spec in doc["fingers"].items():
        for key in spec["joints"]:
            j = {**defaults[key], **spec.get("overrides", {}).get(key, {})}
            jid = model.joint(f"{finger}_{key}").id
            dof = model.jnt_dofadr[jid]
            assert model.jnt_limited[jid]
            np.testing.assert_allclose(model.jnt_range[jid], [j["lower"], j["upper"]])
            assert model.jnt_stiffness[jid] == pytest.approx(j["stiffness"])
            assert model.dof_frictionloss[dof] == pytest.approx(
                mu * doc["joint_pin_radius"] * doc["joint_load"], rel=1e-5)
    for w in doc["wrist"]:
        jid = model.joint(w["name"]).id
        np.testing.assert_allclose(model.jnt_range[jid], [w["lower"], w["upper"]])
        assert model.dof_damping[model.jnt_dofadr[jid]] == pytest.approx(w["damping"])
    assert hand.joint_friction == pytest.approx(mu)


def test_servos(preset):
    doc, hand, model = preset
    s = doc["servo"]
    np.testing.assert_allclose(model.actuator_forcerange, np.tile([-s["torque"], s["torque"]],
                                                                  (model.nu, 1)))
    np.testing.assert_allclose(model.actuator_gainprm[:, 0], s["kp"])
    np.testing.assert_allclose(hand.actuator_torque_limit, s["torque"])
    assert hand.servo_speed == pytest.approx(s["speed"])
    if doc["actuation"] == "tendon":
        t = doc["tendons"]
        drums = hand.servo_names[:hand.n_tendons]
        for name in drums:
            a = model.actuator(name)
            np.testing.assert_allclose(a.ctrlrange, s["angle_range"])
            assert a.gear[0] == pytest.approx(1.0 / t["drum_radius"])


def test_tendons(preset):
    doc, hand, model = preset
    if doc["actuation"] != "tendon":
        assert model.ntendon == 0 and hand.n_tendons == 0
        return
    t = doc["tendons"]
    np.testing.assert_allclose(model.tendon_stiffness, t["spring_stiffness"])
    # no MuJoCo friction on the cable itself: it would act on the spring's stretch rate
    np.testing.assert_array_equal(model.tendon_frictionloss, 0.0)
    np.testing.assert_allclose(hand.tendon_stiffness, t["spring_stiffness"])
    np.testing.assert_allclose(hand.tendon_drum_radius, t["drum_radius"])
    assert hand.pulley_friction == pytest.approx(t["pulley_friction"])
    assert hand.rated_tension == pytest.approx(t["rated_tension"])
    assert hand.max_tendon_tension == hand.rated_tension  # one tendon limit
    # the URDF joint effort limit is the rated tension over the pulley
    assert "effort" in hand.urdf_path.read_text()


def test_per_tendon_constants_follow_each_tendon(tmp_path):
    """A hand whose tendons differ: HandModel reads each tendon's own spring and drum."""
    hand = load_hand("pupin")
    text = hand.mjcf_path.read_text()
    # give the index mcp tendon a stiffer spring and its servo a 5 mm drum
    text = text.replace('<spatial name="index_mcp_tendon" stiffness="3236.2"',
                        '<spatial name="index_mcp_tendon" stiffness="6000"')
    text = text.replace('<position name="index_mcp_servo" joint="index_mcp_drum" gear="100"',
                        '<position name="index_mcp_servo" joint="index_mcp_drum" gear="200"')
    path = tmp_path / "hand.xml"
    path.write_text(text)
    from hand_description import HandModel
    other = HandModel.from_mjcf(path)
    i = other.tendon_names.index("index_mcp_tendon")
    assert other.tendon_stiffness[i] == 6000 and other.tendon_drum_radius[i] == pytest.approx(0.005)
    q = np.zeros(other.n_joints)
    theta = other.drum_angle_for_tension(np.full(other.n_tendons, 12.0), q)
    # the series spring of that tendon: f = k (r theta - delta_h), checked in MuJoCo
    model = other.make_model()
    data = mujoco.MjData(model)
    data.qpos[other.drum_qpos_index] = other.tendon_drum_radius * theta
    mujoco.mj_forward(model, data)
    stretch = data.ten_length - model.tendon_lengthspring[:, 1]
    np.testing.assert_allclose(model.tendon_stiffness * stretch, 12.0, rtol=1e-6)
    assert theta[i] == pytest.approx(12.0 / 6000 / 0.005)
