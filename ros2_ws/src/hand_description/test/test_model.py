"""HandModel geometry: P(q) is the virtual-work transpose of MuJoCo's tendon lengths."""

import numpy as np
import pytest

from hand_description import HandModel, load_hand


@pytest.fixture(scope="module")
def pupin():
    return load_hand("pupin")


def _fd_P(hand, q, eps=1e-6):
    out = np.zeros((hand.n_joints, hand.n_tendons))
    for i in range(hand.n_joints):
        dq = np.zeros(hand.n_joints)
        dq[i] = eps
        out[i] = (hand.delta_h(q + dq) - hand.delta_h(q - dq)) / (2 * eps)
    return out


def test_P_matches_finite_differences_of_mujoco_lengths(pupin):
    rng = np.random.default_rng(7)
    lo, hi = pupin.joint_limits.T
    for _ in range(6):
        q = rng.uniform(lo, hi)
        assert pupin.P(q) == pytest.approx(_fd_P(pupin, q), abs=1e-7)


def test_P_structure(pupin):
    """Each tendon flexes its own joint with moment arm = pulley radius; full row rank."""
    q = pupin.joint_limits.mean(axis=1)
    P = pupin.P(q)
    assert P.shape == (23, 20)
    for t, name in enumerate(pupin.tendon_names):
        j = pupin.joint_names.index(name.removesuffix("_tendon"))
        radius = next(jt.pulley_radius for f in pupin.parameters.fingers for jt in f.joints
                      if jt.name == pupin.joint_names[j])
        assert P[j, t] == pytest.approx(radius, rel=1e-6)
    flex = [i for i, n in enumerate(pupin.joint_names[:20]) if not n.endswith("_abd")]
    assert np.all(P[flex] >= -1e-6)  # every tendon flexes every flexion joint it crosses
    # (over the whole range and about the abduction joints: test_routing.py)
    assert np.allclose(P[20:], 0.0)  # routed through the wrist centre: no wrist coupling
    assert np.linalg.matrix_rank(P[:20]) == 20


def test_delta_h_zero_at_rest_positive_on_flexion(pupin):
    assert pupin.delta_h(np.zeros(23)) == pytest.approx(np.zeros(20), abs=1e-12)
    q = pupin.joint_limits[:, 1].copy()
    q[20:] = 0.0
    assert np.all(pupin.delta_h(q) > 0)
    wrist_only = np.zeros(23)
    wrist_only[20:] = [1.0, 0.3, -0.8]
    assert pupin.delta_h(wrist_only) == pytest.approx(np.zeros(20), abs=1e-9)


def test_alpha_is_the_unwinding_wrap(pupin):
    """Driving pulleys are pre-wrapped: alpha falls one to one as the joint flexes."""
    q0, q1 = np.zeros(23), pupin.joint_limits.mean(axis=1)
    q1[20:] = 0
    a0, a1 = pupin.alpha(q0), pupin.alpha(q1)
    assert np.all(a0 > 0) and np.all(a1 > 0)
    own = [pupin.joint_names.index(n.removesuffix("_tendon")) for n in pupin.tendon_names]
    assert a0 - a1 == pytest.approx(q1[own], abs=1e-6)


def test_tip_positions_in_forearm_frame(pupin):
    tips = pupin.tip_positions(np.zeros(23))
    assert tips.shape == (5, 3)
    p = pupin.parameters
    for f, tip in zip(p.fingers, tips):
        expected = f.base_pos + f.base_x * sum(f.links.values())
        assert tip == pytest.approx(expected, abs=1e-9)
    q = np.zeros(23)
    q[[5, 6, 7]] = [0.8, 0.8, 0.6]  # index flexes toward the palm normal +z
    assert pupin.tip_positions(q)[1, 2] > 0.03
    assert pupin.palm_normal == pytest.approx([0, 0, 1])


def test_make_model_is_fresh(pupin):
    a, b = pupin.make_model(), pupin.make_model()
    assert a is not b
    a.opt.timestep = 0.01
    assert b.opt.timestep == 0.001


def test_series_spring_helpers(pupin):
    q = pupin.joint_limits.mean(axis=1)
    f = np.linspace(0, 30, 20)
    theta = pupin.drum_angle_for_tension(f, q)
    assert pupin.tendon_tension(theta, q) == pytest.approx(f, abs=1e-9)
    assert np.all(pupin.tendon_tension(theta - 1.0, q)[f < 30] >= 0)


def test_from_mjcf_on_generated_file(pupin):
    other = HandModel.from_mjcf(pupin.mjcf_path)
    assert other.name == "pupin"
    assert other.joint_names == pupin.joint_names
    assert other.tendon_names == pupin.tendon_names and other.servo_names == pupin.servo_names
    assert other.spring_stiffness == pupin.spring_stiffness
    assert other.drum_radius == pupin.drum_radius
    q = pupin.joint_limits.mean(axis=1)
    assert other.P(q) == pytest.approx(pupin.P(q))


FOREIGN = """<mujoco model="gripper"><worldbody><body name="forearm">
 <site name="s0" pos="-0.1 0 0.01"/>
 <body name="spool" pos="-0.1 0 0"><joint name="spool" type="slide" axis="-1 0 0"/>
  <geom size="0.005" mass="0.01"/><site name="d0" pos="0 0 0.01"/></body>
 <body name="a_proximal"><joint name="a_flex" axis="0 -1 0" range="0 1.5"/>
  <geom type="capsule" fromto="0 0 0 0.04 0 0" size="0.008"/>
  <site name="a_tip" pos="0.04 0 0"/><site name="ins" pos="0.02 0 0.01"/></body>
</body></worldbody>
<tendon><spatial name="pull" stiffness="1000" springlength="0 0.12">
 <site site="d0"/><site site="ins"/></spatial></tendon>
<actuator><position name="pull_motor" joint="spool" kp="100"/></actuator></mujoco>"""


def test_from_mjcf_any_hand(tmp_path):
    path = tmp_path / "gripper.xml"
    path.write_text(FOREIGN)
    hand = HandModel.from_mjcf(path)
    assert hand.joint_names == ["a_flex"]  # the drum slide joint is not a hand joint
    assert hand.tendon_names == ["pull"] and hand.servo_names == ["pull_motor"]
    assert hand.finger_names == ["a"] and hand.spring_stiffness == 1000
    assert hand.tendon_slack_length == pytest.approx([0.12])
    q = np.array([0.7])
    assert hand.P(q) == pytest.approx(_fd_P(hand, q), abs=1e-8)
    assert hand.tip_positions(np.zeros(1))[0] == pytest.approx([0.04, 0, 0])


def test_sliding_wrap_grows_with_the_joints_a_cable_crosses(pupin):
    """Geometry: the dip flexor runs along the proximal and middle links; bending the pip
    joint between them by d turns the cable by d more over those two crossings (once the
    small bowstring kinks of the straight finger have flipped, from 0.3 rad on)."""
    crossings = [i for i, n in enumerate(pupin.crossing_names)
                 if n in ("index_dip_tendon@index_proximal", "index_dip_tendon@index_middle")]
    assert len(crossings) == 2

    def wrap(pip):
        q = np.zeros(23)
        q[pupin.joint_names.index("index_pip")] = pip
        return pupin.crossing_wraps(q)[crossings].sum()

    assert wrap(1.2) - wrap(0.3) == pytest.approx(0.9, abs=1e-6)
    # per tendon, the sliding wrap is the sum over its crossings; none where it is anchored
    q = pupin.joint_limits.mean(axis=1)
    q[20:] = 0
    per_tendon = np.bincount(pupin.crossing_tendon, pupin.crossing_wraps(q), pupin.n_tendons)
    assert pupin.sliding_wrap(q) == pytest.approx(per_tendon)
    assert not any(n.endswith(("_distal",)) for n in pupin.crossing_names
                   if n.startswith("index_dip_tendon"))
