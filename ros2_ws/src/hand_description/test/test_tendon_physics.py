"""In MuJoCo, a tendon only pulls: zero force when slack, k * stretch when taut."""

import mujoco
import numpy as np
import pytest

from hand_description import load_hand


@pytest.fixture(scope="module")
def pupin():
    return load_hand("pupin")


def _drum_forces(hand, model, q, drum):
    data = mujoco.MjData(model)
    data.qpos[hand.qpos_index] = q
    data.qpos[hand.drum_qpos_index] = drum
    mujoco.mj_forward(model, data)
    dofs = model.jnt_dofadr[[model.joint(n).id for n in hand.drum_joint_names]]
    stretch = data.ten_length - model.tendon_lengthspring[:, 1]
    return data, stretch, data.qfrc_spring[dofs]


def test_slack_tendon_has_no_force(pupin):
    model = pupin.make_model()
    q = pupin.joint_limits.mean(axis=1)
    drum = pupin.drum_radius * pupin.drum_angle_for_tension(np.zeros(20), q) - 0.002
    data, stretch, force = _drum_forces(pupin, model, q, drum)
    assert np.all(stretch < 0)
    assert force == pytest.approx(np.zeros(20), abs=1e-12)
    # and the finger joints feel only their return springs
    own = pupin.joint_stiffness * (q - pupin.joint_springref)
    assert data.qfrc_spring[pupin.dof_index] == pytest.approx(-own, abs=1e-12)


def test_taut_tendon_pulls_with_k_stretch(pupin):
    model = pupin.make_model()
    q = pupin.joint_limits.mean(axis=1)
    f = np.linspace(1.0, 30.0, 20)
    drum = pupin.drum_radius * pupin.drum_angle_for_tension(f, q)
    data, stretch, force = _drum_forces(pupin, model, q, drum)
    assert stretch * pupin.spring_stiffness == pytest.approx(f, rel=1e-6)
    assert -force == pytest.approx(f, rel=1e-6)  # the drum is pulled back toward the hand
    # eq. (2): the spring's joint torques are P f (plus the joints' own return springs)
    own = -pupin.joint_stiffness * (q - pupin.joint_springref)
    assert data.qfrc_spring[pupin.dof_index] == pytest.approx(pupin.P(q) @ f + own, abs=1e-8)


def test_servo_actuators(pupin):
    model = pupin.make_model()
    data = mujoco.MjData(model)
    theta = 1.3
    data.qpos[pupin.drum_qpos_index[5]] = pupin.drum_radius * theta
    data.ctrl[5] = theta + 1.0  # a big error saturates at stall torque
    mujoco.mj_forward(model, data)
    assert data.actuator_length[5] == pytest.approx(theta)  # actuator length = drum angle
    assert data.actuator_force[5] == pytest.approx(pupin.servo_torque)
    drum_dof = model.jnt_dofadr[model.joint(pupin.drum_joint_names[5]).id]
    assert data.qfrc_actuator[drum_dof] == pytest.approx(pupin.servo_torque / pupin.drum_radius)
    assert model.actuator_ctrlrange[20:] == pytest.approx(pupin.joint_limits[20:])
    assert model.actuator_forcerange == pytest.approx(np.tile([-0.89, 0.89], (23, 1)))
    assert model.dof_frictionloss[model.jnt_dofadr[model.joint("index_mcp").id]] > 0
    assert model.jnt_stiffness[model.joint("index_mcp").id] > 0


def test_fingertip_sensors_are_named_for_what_they_measure(pupin):
    """`<f>_distal_touch` sums contact normal force on the distal link (none here);
    `<f>_distal_joint_force` is the force its parent exerts on it through the last joint:
    with nothing touching, tendons off and the hand at rest, the distal link's weight."""
    model = pupin.make_model()
    model.tendon_stiffness[:] = 0.0  # only gravity and the joint act on the distal link
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=3000)  # at rest on the return springs' stops
    assert np.abs(data.qacc[pupin.dof_index]).max() < 1e-3
    for f in pupin.finger_names:
        touch, joint = model.sensor(f"{f}_distal_touch"), model.sensor(f"{f}_distal_joint_force")
        assert touch.type == mujoco.mjtSensor.mjSENS_TOUCH
        assert joint.type == mujoco.mjtSensor.mjSENS_FORCE
        assert data.sensordata[touch.adr[0]] == 0.0
        weight = model.body(f"{f}_distal").mass[0] * 9.81
        force = data.sensordata[joint.adr[0]:joint.adr[0] + 3]
        assert np.linalg.norm(force) == pytest.approx(weight, rel=1e-3)
    for body in ["forearm", "palm"] + [f"{f}_{ln}" for f in pupin.finger_names
                                       for ln in ("proximal", "middle", "distal")]:
        assert model.body(body).id >= 0


def test_closing_is_stable_and_curls_toward_the_palm(pupin):
    """Drive the drums to a mid-flexion posture at 5 rad/s: no blow-up, fingers curl +z."""
    model = pupin.make_model()
    data = mujoco.MjData(model)
    q_goal = pupin.joint_limits.mean(axis=1)
    q_goal[20:] = 0.0
    f = np.where([n.endswith("abd_tendon") for n in pupin.tendon_names], 0.5, 8.0)
    goal = np.zeros(model.nu)
    goal[:20] = pupin.drum_angle_for_tension(f, q_goal)
    step = pupin.servo_speed * model.opt.timestep
    for _ in range(1500):
        data.ctrl[:] += np.clip(goal - data.ctrl, -step, step)
        mujoco.mj_step(model, data)
    q = data.qpos[pupin.qpos_index]
    assert np.all(np.isfinite(data.qpos))
    assert np.all(q >= pupin.joint_limits[:, 0] - 0.05)
    assert np.all(q <= pupin.joint_limits[:, 1] + 0.05)
    flex = [i for i, n in enumerate(pupin.joint_names) if n.endswith(("mcp", "pip", "dip"))]
    assert np.all(q[flex] > 0.2)
    assert np.all(pupin.tip_positions(q)[1:, 2] > 0.02)


def test_holds_a_2p75_cm_sphere_with_the_palm_turned_sideways(pupin, tmp_path):
    """Seed 004's sphere (r = 2.75 cm) placed on the palm, fingers close with 10 N tendons,
    then the forearm twists 90 deg: the sphere stays in the hand."""
    r = 0.0275
    c = pupin.palm_center + pupin.palm_normal * (r + 0.001)
    xml = (f'<mujoco><include file="{pupin.mjcf_path}"/><worldbody><body name="ball" '
           f'pos="{c[0]} {c[1]} {c[2]}"><freejoint/><geom type="sphere" size="{r}" mass="0.05" '
           'condim="4" friction="1 0.005 0.0001" solref="0.005 1"/></body></worldbody></mujoco>')
    (tmp_path / "grasp.xml").write_text(xml)
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "grasp.xml"))
    data = mujoco.MjData(model)
    q_goal = np.zeros(23)
    for f in ("index", "middle", "ring", "little"):
        for j, v in (("mcp", 1.2), ("pip", 1.2), ("dip", 0.8)):
            q_goal[pupin.joint_names.index(f"{f}_{j}")] = v
    for j, v in (("abd", 0.9), ("mcp", 0.5), ("pip", 0.6), ("dip", 0.5)):
        q_goal[pupin.joint_names.index(f"thumb_{j}")] = v
    force = np.array([10.0 if n.startswith("thumb") or not n.endswith("abd_tendon") else 0.5
                      for n in pupin.tendon_names])
    roll = pupin.servo_names.index("forearm_roll_servo")
    step = pupin.servo_speed * model.opt.timestep
    for i in range(4500):
        s = min(1.0, i / 2000)
        goal = np.zeros(model.nu)
        goal[:20] = pupin.drum_angle_for_tension(force * s, q_goal * s)
        goal[roll] = np.pi / 2 * min(1.0, max(0.0, (i - 2500) / 1000))
        data.ctrl[:] += np.clip(goal - data.ctrl, -step, step)
        mujoco.mj_step(model, data)
    ball = data.xpos[model.body("ball").id]
    palm = data.site_xpos[model.site("palm_center").id]
    assert data.qpos[pupin.qpos_index[20]] > 1.4  # palm now faces sideways
    assert np.linalg.norm(ball - palm) < 0.06
