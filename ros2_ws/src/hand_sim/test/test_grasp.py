"""The scripted grasp holds seed 004's 2.75 cm sphere, and the check fails when it does not.

Held means (issue): after the first fingertip contact the sphere moves less than 5 mm
relative to the palm over 3 s, and at least 3 fingertips, the thumb among them, press on
the sphere itself (contacts with the sphere's geom, not with the palm or each other).
Computed here straight from MuJoCo's state, not through grasp_evaluation.
"""

import mujoco
import numpy as np
import pytest

from hand_description import load_hand
from hand_sim.grasp_evaluation import GraspEvaluation, in_frame
from hand_sim.scenes import scene_objects
from hand_sim.scripted_grasp import closing_targets
from hand_sim.simulation import HandSimulation

HAND = load_hand("pupin")


def _sphere_contact_by_tip(sim):
    """Force magnitude, N, of each fingertip (distal link) on the sphere's geom, summed
    over the contacts MuJoCo reports between exactly those two geoms."""
    m, d = sim.model, sim.data
    sphere = m.geom("sphere_geom").id
    out = np.zeros(len(HAND.finger_names))
    f6 = np.zeros(6)
    for i in range(d.ncon):
        g1, g2 = d.contact[i].geom1, d.contact[i].geom2
        if sphere not in (g1, g2):
            continue
        other = g2 if g1 == sphere else g1
        for k, finger in enumerate(HAND.finger_names):
            if other == m.geom(f"{finger}_distal_geom").id:
                mujoco.mj_contactForce(m, d, i, f6)
                out[k] += np.linalg.norm(f6[:3])
    return out


def run_grasp(force_scale=1.0, friction=None, seconds=4.0):
    """Close the hand on the sphere (one set of targets, as the demo sends) and record,
    every 10 ms: time, sphere centre in the palm frame, tip forces on the sphere."""
    sim = HandSimulation(HAND, scene_objects("sphere", HAND))
    if friction is not None:  # MuJoCo takes the larger of the two geoms': set all
        sim.model.geom_friction[:, 0] = friction
    sim.set_targets(np.arange(len(HAND.servo_names)), closing_targets(HAND, force_scale))
    palm, sphere = sim.model.body("palm").id, sim.model.body("sphere").id
    rows = []
    for _ in range(int(seconds / 0.01)):
        sim.step(10)
        rot = sim.data.xmat[palm].reshape(3, 3)
        rel = rot.T @ (sim.data.xpos[sphere] - sim.data.xpos[palm])
        rows.append((sim.time, rel, _sphere_contact_by_tip(sim)))
    return sim, rows


def held(rows, touch=0.1):
    """(moved m, fingers touching at the end, first contact s) per the issue's rule."""
    first = next(i for i, (_, _, f) in enumerate(rows) if np.any(f > touch))
    t0, ref, _ = rows[first]
    window = [r for r in rows[first:] if r[0] <= t0 + 3.0 + 1e-9]
    assert window[-1][0] >= t0 + 3.0 - 0.011, "not observed for 3 s after first contact"
    moved = max(np.linalg.norm(rel - ref) for _, rel, _ in window)
    touching = [f for f, v in zip(HAND.finger_names, window[-1][2]) if v > touch]
    return moved, touching, t0


@pytest.fixture(scope="module")
def nominal():
    return run_grasp()


def test_scripted_grasp_holds_the_sphere(nominal):
    _, rows = nominal
    moved, touching, _ = held(rows)
    assert moved < 0.005, f"sphere moved {1000 * moved:.1f} mm relative to the palm"
    assert len(touching) >= 3 and "thumb" in touching, touching


def test_grasp_evaluation_agrees(nominal):
    """The demo's evaluator, fed from HandSimulation's own readouts, says the same."""
    sim, rows = nominal
    moved, touching, first = held(rows)
    ev = GraspEvaluation(HAND.finger_names)
    for t, rel, forces in rows:
        ev.add(t, rel, forces)
    result = ev.result()
    assert result.holds and result.first_contact == pytest.approx(first)
    assert result.moved == pytest.approx(moved) and result.touching == touching
    # HandSimulation's per-object readout is the same contact force, and it is what the
    # fingertips' tip_wrench reports (the sphere is the only non-hand thing they touch)
    np.testing.assert_allclose(sim.tip_object_forces("sphere"), rows[-1][2], rtol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(sim.tip_wrenches()[:, :3], axis=1),
                               rows[-1][2], rtol=1e-6, atol=1e-9)
    pos, rot = sim.body_pose("palm")
    np.testing.assert_allclose(in_frame(sim.object_position("sphere"), pos, rot), rows[-1][1])


@pytest.mark.parametrize("weakened", [dict(force_scale=0.5), dict(friction=0.1)],
                         ids=["grasp force halved", "friction 0.1"])
def test_the_check_fails_on_a_weak_grasp(weakened):
    """The same check with the grasp force halved (the fingertips lose the sphere) or the
    skin friction at 0.1 (the sphere is squeezed out of the hand) says: not held."""
    _, rows = run_grasp(**weakened)
    moved, touching, _ = held(rows)
    assert not (moved < 0.005 and len(touching) >= 3 and "thumb" in touching)


def test_self_contact_is_not_a_tip_wrench():
    """The index fingertip pressed against the middle finger: that is the hand touching
    itself, reported apart; tip_wrench stays zero."""
    sim = HandSimulation(HAND)
    J = HAND.joint_names.index
    for name, value in (("middle_abd", 0.2), ("index_pip", 0.5), ("index_dip", 0.5)):
        sim.data.qpos[sim.joint_qpos[J(name)]] = value
    mujoco.mj_forward(sim.model, sim.data)
    index = HAND.finger_names.index("index")
    assert np.linalg.norm(sim.tip_self_wrenches()[index, :3]) > 0.5
    assert np.all(sim.tip_wrenches() == 0)
