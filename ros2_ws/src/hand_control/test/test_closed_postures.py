"""Closed grasp postures held in free space, in-process on the real simulator (hand_sim's
HandSimulation: capstan friction at every crossing, drums, series springs), no DDS.

Targets: the demonstrator's closed postures (hand_sim: each finger stopped where it first
touches the object) through the retargeting core (hand_skill_capture), i.e. what the
capture sends the robot. Oracle for what can be held at all, independent of the
controller's model and allocator: the simulator's own MuJoCo model at the target (static
torque qfrc_bias - qfrc_spring, cable Jacobian ten_J), one square 4x4 solve per finger.
Where every tension is at least the pretension the finger must settle within 0.02 rad per
joint; where one would have to push (pull-only cables), the controller must say so with
a residual instead (see the README: what the hand can hold)."""

import mujoco
import numpy as np
import pytest

from hand_control.controller import TendonController
from hand_description import load_hand
from hand_sim.demonstrator import close_on_object
from hand_sim.demonstrator_scene import build_scene
from hand_sim.grasp_trajectories import REST, grasp_by_name, posture
from hand_sim.simulation import HandSimulation
from hand_skill_capture.capture_pipeline import JOINT_NAMES as HUMAN_JOINTS
from hand_skill_capture.retarget import Retargeter

HAND = load_hand("pupin")
J = HAND.joint_names
PERIOD = 0.004  # 250 Hz, the node's default, with one period of transport delay
TOL = 0.02      # rad, the controller's settling band (the step tests)
MIN_TENSION = 0.2
FINGERS = ("thumb", "index", "middle", "ring", "little")


def retargeted_closed(name: str) -> np.ndarray:
    """The demonstrator's closed posture of grasp `name` (as hand_sim's Demonstrator
    builds it, without its camera) through the retargeting config: robot targets."""
    human = load_hand("human22")
    g = grasp_by_name(name)
    lim = human.joint_limits
    rest = posture(human.joint_names, **(g.rest or REST))
    pre = posture(human.joint_names, **g.preshape)
    closed = np.clip(posture(human.joint_names, **g.closed), lim[:, 0], lim[:, 1])
    model = build_scene(human, g.held, 0.75, 43.0, 64, 48)
    data = mujoco.MjData(model)
    rest = close_on_object(model, data, human, g.held.name, np.zeros_like(rest), rest,
                           g.contact_fingers)
    pre = close_on_object(model, data, human, g.held.name, rest, pre, g.contact_fingers)
    closed = close_on_object(model, data, human, g.held.name, pre, closed, g.contact_fingers)
    h = np.array([closed[human.joint_names.index(n)] for n in HUMAN_JOINTS])
    return Retargeter.from_yaml()(h).positions


def static_tensions(sim: HandSimulation, q: np.ndarray) -> dict[str, np.ndarray]:
    """Per finger, the tensions that hold q against springs and gravity in the
    simulator's model (joint order abd, mcp, pip, dip; tendons likewise)."""
    m = sim.model
    d = mujoco.MjData(m)
    d.qpos[sim.joint_qpos] = q
    mujoco.mj_forward(m, d)
    tau = (d.qfrc_bias - d.qfrc_spring)[sim.joint_dof]
    jac = np.zeros((m.ntendon, m.nv))
    if hasattr(m, "ten_J_rownnz"):  # MuJoCo >= 4: sparse
        nnz = int(m.ten_J_rownnz.sum())
        jac[np.repeat(np.arange(m.ntendon), m.ten_J_rownnz), m.ten_J_colind[:nnz]] = \
            d.ten_J[:nnz]
    else:
        jac = d.ten_J.reshape(m.ntendon, m.nv)
    P = -jac[sim.tendon_ids][:, sim.joint_dof].T  # a pulled cable shortens its path
    out = {}
    for f in FINGERS:
        ji = [i for i, n in enumerate(J) if n.startswith(f + "_")]
        ti = [i for i, n in enumerate(HAND.tendon_names) if n.startswith(f + "_")]
        out[f] = np.linalg.solve(P[np.ix_(ji, ti)], tau[ji])
    return out


def hold(target: np.ndarray, seconds: float = 2.6):
    """Close from the initial posture to target over 1 s (minimum jerk), then hold; mean
    error and mean residual over the last 0.25 s."""
    sim = HandSimulation(HAND, (), scene=False)
    ctl = TendonController(HAND, min_tension=MIN_TENSION)
    q0 = sim.joint_positions()
    pending, t, errors, residuals = None, 0.0, [], []
    while t < seconds:
        s = min(t, 1.0)
        ref = q0 + (target - q0) * s ** 3 * (10 - 15 * s + 6 * s * s)
        out = ctl.update(sim.joint_positions(), sim.joint_velocities(), ref, dt=PERIOD)
        if pending is not None:
            sim.set_targets(np.arange(len(HAND.servo_names)), pending)
        pending = out.servo_positions
        sim.step(round(PERIOD / sim.timestep))
        t += PERIOD
        if t > seconds - 0.25:
            errors.append(target - sim.joint_positions())
            residuals.append(out.residual)
    return sim, np.mean(errors, axis=0), np.mean(residuals, axis=0)


# Known defect (deterministic, measured): in the pinch the middle finger settles 1.8 deg
# over on the MCP and 2.2 / 1.5 deg short on the PIP / DIP, with every tension that holds
# the target positive (1.3-3.0 N). It does not change with capstan_band 0.02-0.05 rad nor
# over 2.6-6 s of hold: a steady error of the controller, not yet explained.
PINCH_MIDDLE_OFF = pytest.mark.xfail(strict=True, raises=AssertionError, reason="hand_control: "
                                     "the pinch's middle finger holds 2 deg off a holdable target")


@pytest.mark.parametrize("grasp", ["precision", "top", pytest.param("pinch", marks=PINCH_MIDDLE_OFF),
                                   "cylindrical", "power"])
def test_closed_posture_is_held_where_the_tendons_can_hold_it(grasp):
    target = retargeted_closed(grasp)
    sim, error, residual = hold(target)
    need = static_tensions(sim, target)
    report = {}
    for f in FINGERS:
        idx = [J.index(f"{f}_{j}") for j in ("mcp", "pip", "dip")]
        report[f] = (np.round(need[f], 2).tolist(), np.round(np.rad2deg(error[idx]), 1).tolist())
    print(f"\n{grasp}: per finger (tensions that hold the target, N; error mcp/pip/dip, deg)",
          report)
    holdable = [f for f in FINGERS if need[f].min() >= MIN_TENSION]
    unholdable = [f for f in FINGERS if need[f].min() < 0.0]
    assert holdable or unholdable
    for f in holdable:
        idx = [i for i, n in enumerate(J) if n.startswith(f + "_")]
        bad = {J[i]: round(float(error[i]), 4) for i in idx if abs(error[i]) >= TOL}
        assert not bad, (grasp, f, "holdable, yet off by (rad)", bad)
    for f in unholdable:  # a cable would have to push: the controller must say so
        idx = [i for i, n in enumerate(J) if n.startswith(f + "_")]
        assert np.abs(residual[idx]).max() > 1e-3, (grasp, f, residual[idx])
