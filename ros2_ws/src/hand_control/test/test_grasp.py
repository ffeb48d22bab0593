"""The controller closes the hand on the 2.75 cm sphere (scene "sphere", gravity on) and
holds it. Judged on user-visible behaviour from the simulator's own MuJoCo contacts (not
the sim's tip_wrench readout): after first contact the sphere moves < 5 mm relative to
the palm over 3 s, and every fingertip (distal link) touches the sphere body itself."""

import mujoco
import numpy as np

from hand_control.controller import TendonController
from hand_control.grasps import SPHERE_CLOSE_TIME, sphere_power_grasp
from hand_control.trajectory import TrajectoryFollower, TrajectoryPoint
from hand_description import load_hand
from hand_sim.scenes import scene_objects
from hand_sim.simulation import HandSimulation

HAND = load_hand("pupin")
PERIOD = 0.004  # 250 Hz, the node's default


def fingertips_on(sim, sphere, distal):
    m, d = sim.model, sim.data
    touching = set()
    for i in range(d.ncon):
        b1, b2 = m.geom_bodyid[d.contact[i].geom1], m.geom_bodyid[d.contact[i].geom2]
        if sphere in (b1, b2):
            other = b2 if b1 == sphere else b1
            if other in distal:
                touching.add(distal[other])
    return touching


def test_controller_grasp_holds_the_sphere_with_all_fingertips():
    sim = HandSimulation(HAND, scene_objects("sphere", HAND), scene=True)
    ctl = TendonController(HAND)
    follower = TrajectoryFollower(HAND.joint_names, *HAND.joint_limits.T, 3.0, 40.0, 0.2)
    follower.hold(sim.joint_positions(), 0.0)
    names, positions, efforts = sphere_power_grasp(HAND)
    follower.set(0.0, None, names, [TrajectoryPoint(SPHERE_CLOSE_TIME, positions, effort=efforts)])
    m, d = sim.model, sim.data
    sphere = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "sphere")
    palm = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "palm_center")
    distal = {int(m.site_bodyid[mujoco.mj_name2id(
        m, mujoco.mjtObj.mjOBJ_SITE, f"{f}_tip")]): f for f in HAND.finger_names}
    first_contact, rel0, path, pending = None, None, [], None
    t = 0.0
    while t < 5.0 and (first_contact is None or t < first_contact + 3.0):
        ref = follower.sample(t)
        out = ctl.update(sim.joint_positions(), sim.joint_velocities(), ref.position,
                         ref.velocity, ref.acceleration, ref.effort, dt=PERIOD)
        if pending is not None:  # one period of transport delay, as over DDS
            sim.set_targets(np.arange(len(HAND.servo_names)), pending)
        pending = out.servo_positions
        sim.step(round(PERIOD / sim.timestep))
        t += PERIOD
        rel = d.xpos[sphere] - d.site_xpos[palm]
        if first_contact is None and fingertips_on(sim, sphere, distal):
            first_contact, rel0 = t, rel.copy()
        if first_contact is not None:
            path.append(np.linalg.norm(rel - rel0))
    assert first_contact is not None, "no fingertip ever touched the sphere"
    moved = 1000 * max(path)
    touching = fingertips_on(sim, sphere, distal)
    print(f"\nfirst fingertip contact at {first_contact:.2f} s; sphere moved at most "
          f"{moved:.1f} mm relative to the palm in the next 3 s; fingertips on it: "
          f"{', '.join(sorted(touching))}")
    assert moved < 5.0
    assert touching == set(HAND.finger_names)
