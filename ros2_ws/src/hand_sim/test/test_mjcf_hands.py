"""The simulation core on tendon hands that are none of ours (no middleware): the MJCF
fixtures of hand_description/test/mjcf_hands (a two-finger gripper with tendon motors, a
passive extensor and a wrist servo; a three-finger hand with drums, series springs and a
joint motor) and the one-pulley drive of one_pulley.xml, whose efforts have a closed form.
Oracles: MuJoCo's own arrays (qfrc_actuator, qfrc_spring, efc_type) and closed forms,
never HandSimulation's own arithmetic."""

import copy
from pathlib import Path

import mujoco
import numpy as np
import pytest

from hand_description import HandModel, load_hand
from hand_sim.simulation import HandSimulation
from hand_sim.timestep import physics_timestep

HANDS = Path(__file__).resolve().parents[2] / "hand_description" / "test" / "mjcf_hands"
PULLEY = Path(__file__).with_name("one_pulley.xml")


def mjcf_hand(name: str) -> HandModel:
    return HandModel.from_mjcf(HANDS / f"{name}.xml")


def mujoco_drive_torques(sim: HandSimulation) -> np.ndarray:
    """MuJoCo's own generalized forces of the drive at the sim's state, per hand joint:
    qfrc_actuator, plus qfrc_spring of a copy of the model whose joints have no springs
    (the return springs are the hand's, not drive; what is left is the tendons' springs)."""
    model = copy.deepcopy(sim.model)
    model.jnt_stiffness[:] = 0.0
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:], data.ctrl[:] = sim.data.qpos, sim.data.qvel, sim.data.ctrl
    mujoco.mj_forward(model, data)
    return (data.qfrc_actuator + data.qfrc_spring)[sim.joint_dof]


def mujoco_warnings(data: mujoco.MjData) -> dict[str, int]:
    """MuJoCo's warning counters that are not zero (as MuJoCo Menagerie's model tests
    check them): bad qpos / qvel / qacc, full contact or constraint buffers, ..."""
    return {mujoco.mjtWarning(i).name: int(data.warning[i].number)
            for i in range(int(mujoco.mjtWarning.mjNWARNING)) if data.warning[i].number}


@pytest.mark.parametrize("name", ["gripper2", "hand3"])
def test_an_mjcf_hand_steps_small_random_controls_for_a_second(name):
    """Loaded, stepped for 1 s of sim time under small random controls changed every
    0.1 s: no NaN, no MuJoCo warning, and the joint efforts published are MuJoCo's."""
    hand = mjcf_hand(name)
    sim = HandSimulation(hand, scene=False)
    lo, hi = hand.ctrl_range.T
    rest = sim.targets.copy()
    rng = np.random.default_rng(11)
    servos = np.arange(len(hand.servo_names))
    per_block = round(0.1 / sim.timestep)
    moved = 0.0
    for _ in range(10):
        # small: within 30 % of each control's range about where it rests
        sim.set_targets(servos, np.clip(rest + 0.3 * (hi - lo) * rng.uniform(-1, 1, len(lo)),
                                        lo, hi))
        sim.step(per_block)
        d = sim.data
        assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))
        assert mujoco_warnings(d) == {}
        # a step leaves forces of the state it started from: both sides at the state now
        mujoco.mj_forward(sim.model, d)
        np.testing.assert_allclose(sim.joint_efforts(), mujoco_drive_torques(sim),
                                   rtol=1e-9, atol=1e-12)
        moved = max(moved, float(np.abs(sim.joint_positions()).max()))
    assert sim.time == pytest.approx(1.0)
    assert moved > 0.05  # the controls did drive the hand


def _pulley(tmp_path, spring: bool) -> HandSimulation:
    xml = PULLEY.read_text()
    if not spring:
        xml = xml.replace('stiffness="1000"', 'stiffness="0"')
    path = tmp_path / "one_pulley.xml"
    path.write_text(xml)
    return HandSimulation(HandModel.from_mjcf(path), scene=False)


@pytest.mark.parametrize("spring, pull, q", [(False, 10.0, 0.0), (False, 10.0, 0.5),
                                             (True, 0.0, 0.0), (True, 10.0, 0.0),
                                             (True, 10.0, 0.5)])
def test_efforts_of_a_pulley_drive_in_closed_form(tmp_path, spring, pull, q):
    """A cable over a 1 cm pulley: tension f gives 0.01 f N m, counted once. The spring
    (k = 1000 N/m) is stretched 1 cm at q = 0 and pays out 1 cm per rad of flexion, the
    motor adds its pull: tau = 0.01 (1000 (0.01 - 0.01 q) + pull) (10 N from the motor
    alone: 0.1 N m, where counting it twice said 0.2)."""
    sim = _pulley(tmp_path, spring)
    sim.data.qpos[sim.joint_qpos] = q
    sim.data.ctrl[sim.actuator_ids] = -pull  # a tendon motor pulls with -force
    mujoco.mj_forward(sim.model, sim.data)
    spring_tension = 1000.0 * (0.01 - 0.01 * q) if spring else 0.0
    expected = 0.01 * (spring_tension + pull)
    assert sim.joint_efforts()[0] == pytest.approx(expected, abs=1e-6)
    assert sim.tendon_tensions()[0] == pytest.approx(spring_tension + pull, abs=1e-4)
    assert sim.joint_efforts()[0] == pytest.approx(mujoco_drive_torques(sim)[0], abs=1e-12)


def _friction_rows(data: mujoco.MjData) -> int:
    kinds = data.efc_type[: data.nefc]
    return int(np.sum(kinds == int(mujoco.mjtConstraint.mjCNSTR_FRICTION_TENDON)))


def test_no_capstan_friction_on_a_hand_whose_model_gives_none():
    """The gripper's MJCF gives its tendons no friction: the sim adds no sliding tendons
    and MuJoCo never sees a tendon friction constraint, however hard the motors pull."""
    sim = HandSimulation(mjcf_hand("gripper2"), scene=False)
    assert sim.model.ntendon == sim.n_tendons == 4
    assert len(sim.sliding_tendon_ids) == 0
    motors = np.array([0, 2])
    sim.set_targets(motors, np.array([-15.0, -15.0]))
    rows = 0
    for _ in range(150):
        sim.step(2)
        rows += _friction_rows(sim.data)
    assert sim.tendon_tensions()[[0, 2]].min() > 10.0  # the flexors are pulled
    assert rows == 0
    np.testing.assert_array_equal(sim.model.tendon_frictionloss, 0.0)


def test_capstan_friction_at_the_mu_the_model_gives():
    """hand3 asks for mu = 0.1 (not the Pupin hand's 0.14): at each cable's first
    crossing (the palm guide) the friction limit is T (1 - e^(-0.1 alpha)) of the
    spring's tension T (seed 003 eq. (4)), and MuJoCo applies it."""
    hand = mjcf_hand("hand3")
    sim = HandSimulation(hand, scene=False)
    assert sim.capstan.mu == pytest.approx(0.1)
    assert len(sim.sliding_tendon_ids) == len(hand.crossing_names) == 6
    drums = np.array([hand.servo_names.index(f"{f}_drum_servo") for f in hand.finger_names])
    # past what the fully flexed fingers take up (4 cm of cable): the springs stretch
    sim.set_targets(drums, np.full(3, 11.0))
    sim.step(2500)
    tension = sim.tendon_tensions()
    assert tension.min() > 5.0
    limits = sim.capstan.update(sim.data, tension)
    first = [sim.capstan.crossings.index(c) for c in sim.capstan.crossings
             if c.body == "forearm"]
    alpha = sim.capstan.alpha[first]
    assert np.all(alpha > 0.1)
    np.testing.assert_allclose(limits[first], tension * (1.0 - np.exp(-0.1 * alpha)),
                               rtol=1e-12)
    sim.step(10)
    assert _friction_rows(sim.data) > 0


def test_the_hands_tendons_and_the_added_sliding_tendons_are_told_apart():
    """The Pupin hand's model in the sim has its 20 tendons and one sliding tendon per
    crossing after them: tendon_ids / n_tendons are the hand's, sliding_tendon_ids the
    rest, and every readout is over the hand's own."""
    hand = load_hand("pupin")
    sim = HandSimulation(hand, scene=False)

    def names(ids):
        return [mujoco.mj_id2name(sim.model, mujoco.mjtObj.mjOBJ_TENDON, int(i)) for i in ids]

    assert sim.n_tendons == hand.n_tendons == 20
    assert names(sim.tendon_ids) == hand.tendon_names
    assert len(sim.sliding_tendon_ids) == sim.model.ntendon - 20 == len(hand.crossing_names)
    assert all("@slide@" in n for n in names(sim.sliding_tendon_ids))
    assert sorted([*sim.tendon_ids, *sim.sliding_tendon_ids]) == list(range(sim.model.ntendon))
    assert sim.tendon_tensions().shape == sim.tendon_excursions().shape == (20,)


def test_the_models_timestep_is_kept_unless_physics_rate_overrides_it():
    own = physics_timestep(0.002)
    assert own.seconds == 0.002 and own.rate == pytest.approx(500.0)
    assert own.describe() == "timestep 0.002 s (500 Hz, the model's own)"
    given = physics_timestep(0.002, 1000.0)
    assert given.seconds == 0.001 and given.describe() == \
        "timestep 0.001 s (1000 Hz, set by physics_rate)"
    # the presets' generated models give 1 ms: the default stays 1 kHz for them
    assert physics_timestep(HandSimulation(load_hand("pupin")).timestep).rate == \
        pytest.approx(1000.0)
    for bad in (-5.0, float("nan")):
        with pytest.raises(ValueError, match="physics_rate must be >= 0"):
            physics_timestep(0.002, bad)
