"""Capstan friction, seed 003 eq. (4), F' = F e^(-mu alpha), checked against the analytic
result in MuJoCo: one cable over one guide of known wrap, a winch on one end and a hanging
weight on the other."""

import math

import mujoco
import numpy as np
import pytest

from hand_description.routing import tendon_crossings
from hand_sim.capstan import CapstanFriction, add_sliding_tendons

MU = 0.14  # seed 003
LOAD = 0.5  # kg
DAMPING = 2.0  # N s/m on the weight, so it settles


def _winch_and_weight(wrap: str) -> str:
    """wrap "half": the cable turns by pi over two guide sites (fixed to the world);
    "quarter": it turns by pi/2 over one. Winch: a position servo on a slide (gravity
    compensated); weight: 0.5 kg on a vertical slide."""
    if wrap == "half":
        guides = '<site name="g1" pos="-0.05 0 0"/><site name="g2" pos="0.05 0 0"/>'
        winch = ('<body name="winch" pos="-0.05 0 -0.3" gravcomp="1"><joint name="pull" '
                 'type="slide" axis="0 0 1"/>')
        path = '<site site="winch_end"/><site site="g1"/><site site="g2"/><site site="load_end"/>'
    else:
        guides = '<site name="g2" pos="0.05 0 0"/>'
        winch = ('<body name="winch" pos="-0.25 0 0" gravcomp="1"><joint name="pull" '
                 'type="slide" axis="1 0 0"/>')
        path = '<site site="winch_end"/><site site="g2"/><site site="load_end"/>'
    length = 0.7 if wrap == "half" else 0.6  # taut, unstretched at the start
    return f"""
<mujoco>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="implicitfast"/>
  <worldbody>
    {guides}
    {winch}
      <geom type="box" size="0.01 0.01 0.01" mass="0.05" contype="0" conaffinity="0"/>
      <site name="winch_end"/>
    </body>
    <body name="weight" pos="0.05 0 -0.3">
      <joint name="lift" type="slide" axis="0 0 1" range="-1 1" damping="{DAMPING}"/>
      <geom type="box" size="0.01 0.01 0.01" mass="{LOAD}" contype="0" conaffinity="0"/>
      <site name="load_end"/>
    </body>
  </worldbody>
  <tendon>
    <spatial name="cable" stiffness="3236" springlength="0 {length}">{path}</spatial>
  </tendon>
  <actuator><position name="servo" joint="pull" kp="2000" kv="40" ctrlrange="-1 1"/></actuator>
</mujoco>"""


def _run(wrap: str, speed: float, friction: bool = True) -> tuple[float, float, float]:
    """Winch moving at `speed` (m/s; < 0 pulls cable in, > 0 pays it out); returns the
    measured tensions (winch side, weight side) and the wrap angle the capstan saw."""
    spec = mujoco.MjSpec.from_string(_winch_and_weight(wrap))
    plain = spec.compile()
    cable = [plain.tendon("cable").id]
    crossings = tendon_crossings(plain, cable)
    crossings = add_sliding_tendons(spec, crossings, plain)
    model = spec.compile()
    data = mujoco.MjData(model)
    capstan = CapstanFriction(model, crossings, cable, MU if friction else 0.0)
    lift_dof = model.joint("lift").dofadr[0]
    # hold 1.5 s (the weight settles on the spring), then move at constant speed
    mujoco.mj_forward(model, data)
    rest = data.qpos[model.joint("pull").qposadr[0]]
    data.ctrl[0] = rest
    wins, loads, acc = [], [], []
    for i in range(5000):
        if i % 5 == 0:
            spring = model.tendon_stiffness[cable[0]] * max(
                data.ten_length[cable[0]] - model.tendon_lengthspring[cable[0], 1], 0.0)
            capstan.update(data, np.array([spring]))
        if i >= 1500:
            data.ctrl[0] += speed * model.opt.timestep
        mujoco.mj_step(model, data)
        if i >= 3000:
            wins.append(abs(data.actuator_force[0]))  # the winch holds the cable's pull
            acc.append(data.qacc[lift_dof])
            # Newton on the weight: cable = m (g + a) + damping v
            loads.append(LOAD * (9.81 + data.qacc[lift_dof]) + DAMPING * data.qvel[lift_dof])
    assert abs(np.mean(acc)) < 0.05, "the weight should move at a steady speed"
    return float(np.mean(wins)), float(np.mean(loads)), float(capstan.alpha[0])


@pytest.mark.parametrize("wrap, alpha", [("half", math.pi), ("quarter", math.pi / 2)])
def test_pulling_in_needs_e_to_the_mu_alpha(wrap, alpha):
    # winch moves away from the guide: the weight rises
    winch, weight, measured_alpha = _run(wrap, -0.02)
    assert measured_alpha == pytest.approx(alpha, abs=1e-3)
    assert winch / weight == pytest.approx(math.exp(MU * alpha), rel=0.05)


@pytest.mark.parametrize("wrap, alpha", [("half", math.pi), ("quarter", math.pi / 2)])
def test_paying_out_holds_back_e_to_the_minus_mu_alpha(wrap, alpha):
    winch, weight, _ = _run(wrap, +0.02)
    assert winch / weight == pytest.approx(math.exp(-MU * alpha), rel=0.05)


def test_without_friction_both_sides_are_equal():
    winch, weight, _ = _run("half", -0.02, friction=False)
    assert winch / weight == pytest.approx(1.0, rel=0.02)


def test_the_hand_simulation_puts_it_where_the_cables_slide():
    """On the pupin hand: one sliding tendon per crossing HandModel reports, friction on
    those only (never on the cable, whose length change is the spring's stretch), zero
    while a cable is slack, and the cable's tension falls along the finger."""
    from hand_description import load_hand
    from hand_sim.simulation import HandSimulation

    hand = load_hand("pupin")
    sim = HandSimulation(hand)
    assert sim.capstan.names and len(sim.capstan.names) == len(hand.crossing_names)
    i = hand.servo_names.index("index_dip_servo")
    sim.set_targets(np.array([i]), np.array([2.0]))
    sim.step(400)  # flexing: the cable slides over the palm, the knuckle guide, the proximal
    # and middle links
    np.testing.assert_array_equal(sim.model.tendon_frictionloss[sim.tendon_ids], 0.0)
    mine = [k for k, c in enumerate(sim.capstan.crossings) if c.tendon_name == "index_dip_tendon"]
    assert [sim.capstan.crossings[k].body for k in mine] == [
        "palm", "index_knuckle", "index_proximal", "index_middle"]
    limits = sim.model.tendon_frictionloss[sim.capstan.slide_ids]
    assert np.all(limits[mine] > 0)
    others = [k for k, c in enumerate(sim.capstan.crossings)
              if sim.tendon_tensions()[hand.tendon_names.index(c.tendon_name)] == 0]
    assert others and np.all(limits[others] == 0)
    # tension after each crossing, from the drum outwards, never rises while pulling in
    after = sim.capstan.tension_after[mine]
    assert np.all(np.diff(after) <= 1e-9) and after[-1] < sim.tendon_tensions()[
        hand.tendon_names.index("index_dip_tendon")]


def test_sliding_tendons_move_as_the_cable_slides():
    """Each sliding tendon's velocity is the rate the cable's path beyond its crossing
    changes: checked against MuJoCo's own spatial tendon over that sub-path."""
    from hand_description import load_hand
    from hand_sim.simulation import HandSimulation

    hand = load_hand("pupin")
    sim = HandSimulation(hand)
    sim.set_targets(np.arange(20), np.full(20, 2.0))
    sim.step(150)  # mid-closing: every finger moving
    mujoco.mj_forward(sim.model, sim.data)
    sim.capstan.update(sim.data, sim.tendon_tensions())  # moment arms of this posture
    mujoco.mj_forward(sim.model, sim.data)
    spec = mujoco.MjSpec.from_file(str(hand.scene_path))
    for c in sim.capstan.crossings:
        t = spec.add_tendon(name=f"oracle {c.name}")
        for hop in c.sub_path:
            t.wrap_site(hop[1]) if hop[0] == "site" else t.wrap_geom(hop[1], hop[2])
    oracle = spec.compile()
    data = mujoco.MjData(oracle)
    data.qpos[:], data.qvel[:] = sim.data.qpos, sim.data.qvel
    mujoco.mj_forward(oracle, data)
    expected = data.ten_velocity[oracle.ntendon - len(sim.capstan.crossings):]
    assert np.abs(expected).max() > 0.01  # the cables do slide
    np.testing.assert_allclose(sim.data.ten_velocity[sim.capstan.slide_ids], expected,
                               atol=1e-4 * np.abs(expected).max())
    # MuJoCo sizes each friction constraint from the tendon's weight at the start
    assert np.all(sim.model.tendon_invweight0[sim.capstan.slide_ids] > 0)
