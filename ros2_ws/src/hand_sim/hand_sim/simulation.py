"""The simulated hand: MuJoCo stepping, servo models, tendon and contact readouts.

No middleware here: `sim_node` wires this class to topics. Names and orders come from
`hand_description.HandModel`, so any MJCF hand it can describe can be simulated.

Physics (seed 003_9124894946db046b):
- rigid bodies, eq. (1): MuJoCo;
- tendons, eq. (2)-(3): each tendon is a MuJoCo spatial tendon with a deadband spring
  (`springlength="0 L"`), so tension is k * max(0, length - L): only when taut;
- servos: position actuators with the S3305 torque limit in the model; the 5.00 rad/s
  no-load speed is enforced here by slewing each servo's set point;
- capstan friction, eq. (4), where each cable slides over a guide or a joint it crosses
  (`capstan.py`): a springless "sliding tendon" per crossing carries MuJoCo dry friction
  set from the tension and the crossing's wrap angle; the series spring's stretch and the
  anchored driving pulley feel none. Only on a hand whose model asks for it
  (`HandModel.pulley_friction` > 0: the tendon presets give seed 003's mu = 0.14); any
  other hand's tendons have the friction its MJCF gives them (MuJoCo's frictionloss).
"""

from __future__ import annotations

from typing import Sequence

import mujoco
import numpy as np

from hand_description import HandModel
from hand_description.routing import tendon_crossings
from hand_sim.capstan import CapstanFriction, add_sliding_tendons
from hand_sim.scene_objects import SceneObject, add_objects, presenter_name


LIMP_DAMPING_FRACTION = 0.02
FRICTION_UPDATE_STEPS = 10  # capstan friction limits follow tension within 10 ms
LIMIT_LEAD_S = 0.02  # s: twice the servo's time constant, damping / kp = 0.178 / 17 = 10 ms
NEAR_LIMIT = 0.7  # above this fraction of the rated tension, limit it every step


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise Hamilton product of (n, 4) quaternions w, x, y, z."""
    aw, ax, ay, az = a.T
    bw, bx, by, bz = b.T
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=1)


class HandSimulation:
    """One MuJoCo model and data of a hand in a scene, plus servo set points.

    ``model`` is the hand's MJCF (in its scene, with any objects) and, on a hand with
    capstan friction (``hand.pulley_friction`` > 0), one springless *sliding tendon* per
    place a cable slides (``capstan.py``, named ``<tendon>@slide@<body>``), added after the
    hand's own tendons: so ``model.ntendon`` is then larger than the hand's tendon count.
    The hand's own tendons are ``tendon_ids`` (model ids in ``hand.tendon_names`` order,
    ``n_tendons`` of them) and the added ones ``sliding_tendon_ids``; every tendon readout
    here (tensions, excursions, rates) is of the hand's own tendons, in that order.
    """

    def __init__(self, hand: HandModel, objects: Sequence[SceneObject] = (),
                 scene: bool = True, present: bool = False) -> None:
        """present: a presenter holds each object at its start pose (a weld to the world)
        until ``release_objects``; ``reset`` engages it again. Default: objects are loose."""
        self.hand = hand
        path = hand.scene_path if scene and hand.scene_path else hand.mjcf_path
        spec = mujoco.MjSpec.from_file(str(path))
        add_objects(spec, objects, present)
        plain = spec.compile()
        crossings = []
        if hand.pulley_friction > 0:  # capstan friction where the model (its preset) asks
            cables = [mujoco.mj_name2id(plain, mujoco.mjtObj.mjOBJ_TENDON, n)
                      for n in hand.tendon_names]
            crossings = tendon_crossings(plain, [c for c in cables if c >= 0])
            crossings = add_sliding_tendons(spec, crossings, plain)
        self.model = spec.compile() if crossings else plain
        self.data = mujoco.MjData(self.model)
        self.object_names = [o.name for o in objects]
        self._presenters = np.array([self._id(mujoco.mjtObj.mjOBJ_EQUALITY, presenter_name(n))
                                     for n in self.object_names] if present else [], dtype=int)
        self._index_model()
        self._rest = self._rest_lengths()
        self.capstan = CapstanFriction(self.model, crossings, self.tendon_ids,
                                       hand.pulley_friction)
        self.estopped = False
        self.reset()

    # -- set-up --------------------------------------------------------------------------
    def _index_model(self) -> None:
        m, hand = self.model, self.hand
        jid = [self._id(mujoco.mjtObj.mjOBJ_JOINT, n) for n in hand.joint_names]
        self.joint_qpos = m.jnt_qposadr[jid]
        self.joint_dof = m.jnt_dofadr[jid]
        self.tendon_ids = np.array([self._id(mujoco.mjtObj.mjOBJ_TENDON, n)
                                    for n in hand.tendon_names], dtype=int)
        self.actuator_ids = np.array([self._id(mujoco.mjtObj.mjOBJ_ACTUATOR, n)
                                      for n in hand.servo_names], dtype=int)
        drums = [self._id(mujoco.mjtObj.mjOBJ_JOINT, n) if n else -1
                 for n in hand.drum_joint_names]
        self.drum_qpos = np.array([m.jnt_qposadr[j] if j >= 0 else -1 for j in drums], dtype=int)
        self.drum_dof = np.array([m.jnt_dofadr[j] if j >= 0 else -1 for j in drums], dtype=int)
        self.tip_sites = np.array([self._id(mujoco.mjtObj.mjOBJ_SITE, n)
                                   for n in hand.tip_site_names], dtype=int)
        self.tip_bodies = m.site_bodyid[self.tip_sites]
        # the hand: every body under the root of its fingertips (or of its first joint)
        anchor = int(self.tip_bodies[0]) if len(self.tip_bodies) else int(
            m.jnt_bodyid[jid[0]]) if jid else 0
        root = int(m.body_rootid[anchor])
        self._hand_body = (m.body_rootid == root) & (np.arange(m.nbody) > 0)
        lo, hi = m.actuator_ctrlrange[self.actuator_ids].T
        limited = m.actuator_ctrllimited[self.actuator_ids].astype(bool)
        self.ctrl_lower = np.where(limited, lo, -np.inf)
        self.ctrl_upper = np.where(limited, hi, np.inf)
        # Position servos (gain and bias on the actuator length) are slew-rate limited.
        self.is_servo = m.actuator_biasprm[self.actuator_ids, 1] < 0
        ten = self.tendon_ids
        self.spring_k = m.tendon_stiffness[ten]
        # MuJoCo's spring is a deadband between these lengths (the series spring: "0 L",
        # so it only pulls, once longer than its slack length L)
        self.spring_lower = m.tendon_lengthspring[ten, 0]
        self.spring_slack = m.tendon_lengthspring[ten, 1]
        # gear of each tendon actuator on each of our tendons (none on the pupin hand)
        on_tendon = (m.actuator_trntype == mujoco.mjtTrn.mjTRN_TENDON)[None, :] & (
            m.actuator_trnid[None, :, 0] == ten[:, None])
        self._tendon_gear = np.where(on_tendon, m.actuator_gear[None, :, 0], 0.0)
        self._has_tendon_actuators = bool(on_tendon.any())
        self._tendon_jac_rows = None
        if hasattr(m, "ten_J_rownnz"):  # MuJoCo >= 4: ten_J is sparse, structure in model
            self._tendon_jac_rows = np.repeat(np.arange(m.ntendon), m.ten_J_rownnz)
        self._index_tension_limit()
        self._tf_bodies = self._tf_tree()
        self._drum_damping = m.dof_damping[self.drum_dof[self.drum_dof >= 0]].copy()

    def _index_tension_limit(self) -> None:
        """The servo (actuator) winding each of our tendons' drums, for the tension limit."""
        m = self.model
        on_joint = m.actuator_trntype == mujoco.mjtTrn.mjTRN_JOINT
        drum_joint = {int(m.jnt_dofadr[j]): j for j in range(m.njnt)}
        servo, tendon = [], []
        for t, dof in enumerate(self.drum_dof):
            if dof < 0:
                continue
            hits = np.flatnonzero(on_joint & (m.actuator_trnid[:, 0] == drum_joint[int(dof)]))
            if len(hits) and self.spring_k[t] > 0:
                servo.append(int(hits[0]))
                tendon.append(t)
        self._limit_servo = np.array(servo, dtype=int)
        position = {int(a): i for i, a in enumerate(self.actuator_ids)}
        self._limit_servo_pos = np.array([position[a] for a in servo], dtype=int)
        self._limit_tendon = np.array(tendon, dtype=int)
        self._limit_gear = m.actuator_gear[self._limit_servo, 0].copy()
        # rated tendon tension (hand_description: the servo's stall torque over the drum
        # radius, seed 003's 89 N): the spring stretch that no set point may ask for
        self.max_tension = float(self.hand.rated_tension) if self.hand.rated_tension > 0 \
            else np.inf
        self._limit_stretch = self.max_tension / self.spring_k[self._limit_tendon]

    def _apply_tension_limit(self) -> bool:
        """Lower each drum servo's set point to what gives at most the rated tension at the
        current tendon path, as a tension-limited servo would: whatever was commanded,
        the series spring is never asked to stretch past max_tension / k (the spring is
        stiff against the servo's own compliance, so the set point bounds the tension).
        True while a tendon is near the limit: then it must be re-applied every step, as
        the path changes under load (a swinging wrist shook 89.8 N out of a 10 ms one)."""
        if not len(self._limit_servo):
            return False
        d, ten = self.data, self.tendon_ids[self._limit_tendon]
        stretch = d.ten_length[ten] - self.spring_slack[self._limit_tendon]
        # where the stretch is heading within the servo's response time
        ahead = stretch + LIMIT_LEAD_S * np.maximum(d.ten_velocity[ten], 0.0)
        ceiling = d.actuator_length[self._limit_servo] + self._limit_gear * (
            self._limit_stretch - ahead)
        d.ctrl[self._limit_servo] = np.minimum(self._setpoint[self._limit_servo_pos], ceiling)
        return bool(np.any(stretch > NEAR_LIMIT * self._limit_stretch))

    def _id(self, kind: mujoco.mjtObj, name: str) -> int:
        index = mujoco.mj_name2id(self.model, kind, name)
        if index < 0:
            raise ValueError(f"model has no {kind.name[6:].lower()} named '{name}'")
        return index

    def _tf_tree(self) -> np.ndarray:
        """(body, parent) rows for /tf: every named body except the servo drums."""
        m = self.model
        rows = []
        for b in range(1, m.nbody):
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b)
            if name and not name.endswith("_drum_body"):
                rows.append((b, int(m.body_parentid[b])))
        tips = list(zip(self.tip_sites, self.hand.tip_site_names))
        self.tf_frames = [(self._body_name(p), self._body_name(b)) for b, p in rows] + [
            (self._body_name(m.site_bodyid[s]), name) for s, name in tips]
        # Fingertip sites are fixed in their links: their poses never change.
        quat = m.site_quat[self.tip_sites]
        self._tip_poses = np.hstack([m.site_pos[self.tip_sites], quat[:, 1:], quat[:, :1]])
        return np.array(rows, dtype=int).reshape(-1, 2)

    # -- commands ------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the initial state: posture, servos, objects, time."""
        mujoco.mj_resetData(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)
        self.targets = np.clip(self.actuator_positions(), self.ctrl_lower, self.ctrl_upper)
        self._setpoint = self.targets.copy()  # slewed toward targets; ctrl is it, limited
        self.data.ctrl[self.actuator_ids] = self.targets
        self._slewing = False
        self._friction_age = FRICTION_UPDATE_STEPS  # update before the first step
        self._limit_age = FRICTION_UPDATE_STEPS
        self._near_limit = False

    def release_objects(self) -> list[str]:
        """The presenter lets go: every object it still holds is free from the next step
        on. The names released (none when nothing was held). ``reset`` holds them again
        (MuJoCo's reset restores each weld's active flag from the model)."""
        held = self.presented
        self.data.eq_active[self._presenters] = 0
        return held

    @property
    def presented(self) -> list[str]:
        """Objects the presenter holds in place now."""
        return [self.object_names[i] for i, e in enumerate(self._presenters)
                if self.data.eq_active[e]]

    def set_targets(self, indices: np.ndarray, values: np.ndarray) -> None:
        """Servo set points (drum angles, rad) for the given servos, clamped to range."""
        if self.estopped:
            return
        self.targets[indices] = np.clip(values, self.ctrl_lower[indices],
                                        self.ctrl_upper[indices])
        self._slewing = True

    def set_estop(self, stop: bool) -> None:
        """Stop: actuation off, servos limp, tendons go slack. Release: hold where we are."""
        self.estopped = bool(stop)
        drums = self.drum_dof[self.drum_dof >= 0]
        if stop:
            self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
            # The drum damping models the powered motor's torque-speed line; an unpowered
            # servo back-drives through its gearbox alone (chosen: 2% of it).
            self.model.dof_damping[drums] = LIMP_DAMPING_FRACTION * self._drum_damping
        else:
            self.model.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
            self.model.dof_damping[drums] = self._drum_damping
            held = np.clip(self.actuator_positions(), self.ctrl_lower, self.ctrl_upper)
            self.targets = held
            self._setpoint = held.copy()
            self.data.ctrl[self.actuator_ids] = held

    def step(self, n: int = 1) -> None:
        """Advance n physics steps, slewing each servo toward its target, holding each
        tendon under the rated tension (every step when near it, else at least every
        FRICTION_UPDATE_STEPS), and updating capstan friction from the tension at least
        every FRICTION_UPDATE_STEPS."""
        while n > 0:
            if self._friction_age >= FRICTION_UPDATE_STEPS:
                if self.capstan.crossings:
                    self.capstan.update(self.data, self.tendon_tensions())
                self._friction_age = 0
            slewing = self._slewing
            if slewing:
                self._slew()  # sets ctrl afresh: limit it again
            if slewing or self._near_limit or self._limit_age >= FRICTION_UPDATE_STEPS:
                self._near_limit = self._apply_tension_limit()
                self._limit_age = 0
            block = 1 if slewing or self._near_limit else min(
                n, FRICTION_UPDATE_STEPS - self._friction_age,
                FRICTION_UPDATE_STEPS - self._limit_age)
            mujoco.mj_step(self.model, self.data, nstep=block)
            self._friction_age += block
            self._limit_age += block
            n -= block

    def _slew(self) -> None:
        """Move each servo's set point toward its target by at most speed * dt."""
        max_move = np.where(self.is_servo, self.hand.servo_speed * self.timestep, np.inf)
        ctrl = self._setpoint
        ctrl += np.clip(self.targets - ctrl, -max_move, max_move)
        self.data.ctrl[self.actuator_ids] = ctrl
        self._slewing = not np.array_equal(ctrl, self.targets)

    @property
    def n_tendons(self) -> int:
        """The hand's own tendons (``model.ntendon`` also counts the sliding tendons)."""
        return len(self.tendon_ids)

    @property
    def sliding_tendon_ids(self) -> np.ndarray:
        """Model ids of the springless tendons added for capstan friction (none when the
        hand has none)."""
        return self.capstan.slide_ids.copy()

    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    # -- readouts ------------------------------------------------------------------------
    def joint_positions(self) -> np.ndarray:
        return self.data.qpos[self.joint_qpos].copy()

    def joint_velocities(self) -> np.ndarray:
        return self.data.qvel[self.joint_dof].copy()

    def joint_efforts(self) -> np.ndarray:
        """Torque driving each joint, N·m: MuJoCo's own generalized forces of the actuators
        (``qfrc_actuator``: direct joint servos and motors, and tendon actuators through
        their tendon, tau = P f) plus those of the hand's tendon springs (the series
        springs, tau = P f; MuJoCo puts them in ``qfrc_spring`` with the joints' return
        springs, which are not drive). A tendon actuator's pull is in ``qfrc_actuator``
        already, so it is not added again from ``tendon_tensions``."""
        tau = self.data.qfrc_actuator.copy()
        if self.n_tendons and np.any(self.spring_k):
            full = np.zeros(self.model.ntendon)
            full[self.tendon_ids] = self._spring_forces()
            tau += self._tendon_forces(full)
        return tau[self.joint_dof]

    def _spring_forces(self) -> np.ndarray:
        """Each of the hand's tendon springs' force along its tendon, N, as MuJoCo's
        passive force: k (upper - L) beyond the upper spring length, k (lower - L) below
        the lower one, 0 in between (negative: it pulls)."""
        length = self.data.ten_length[self.tendon_ids]
        return -self.spring_k * (np.maximum(length - self.spring_slack, 0.0)
                                 + np.minimum(length - self.spring_lower, 0.0))

    def _tendon_forces(self, forces: np.ndarray) -> np.ndarray:
        """J^T f over all dofs: the generalized force of forces along every tendon of the
        model (positive lengthens it, so a pull is negative)."""
        m, d = self.model, self.data
        if self._tendon_jac_rows is None:  # MuJoCo 3: dense ten_J
            return d.ten_J.reshape(m.ntendon, m.nv).T @ forces
        nnz = len(self._tendon_jac_rows)
        return np.bincount(m.ten_J_colind[:nnz], weights=d.ten_J[:nnz] *
                           forces[self._tendon_jac_rows], minlength=m.nv)

    def tendon_tensions(self) -> np.ndarray:
        """Tension, N >= 0: the series spring when taut, plus any tendon actuator's pull."""
        length = self.data.ten_length[self.tendon_ids]
        spring = self.spring_k * np.maximum(length - self.spring_slack, 0.0)
        if self._has_tendon_actuators:  # a motor on the tendon pulls with negative force
            spring += np.maximum(-(self._tendon_gear @ self.data.actuator_force), 0.0)
        return spring

    def tendon_excursions(self) -> np.ndarray:
        """Cable pulled in at the joints relative to the initial posture, m (delta_h)."""
        drum = np.where(self.drum_qpos >= 0, self.data.qpos[self.drum_qpos], 0.0)
        return self._rest + drum - self.data.ten_length[self.tendon_ids]

    def tendon_rates(self) -> np.ndarray:
        drum = np.where(self.drum_dof >= 0, self.data.qvel[self.drum_dof], 0.0)
        return drum - self.data.ten_velocity[self.tendon_ids]

    def _rest_lengths(self) -> np.ndarray:
        """Path lengths in the initial posture, drums excluded: where excursion is 0."""
        probe = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, probe)
        drum = np.where(self.drum_qpos >= 0, probe.qpos[self.drum_qpos], 0.0)
        return probe.ten_length[self.tendon_ids] - drum

    def actuator_positions(self) -> np.ndarray:
        """Servo drum angles, rad (actuator length: the model's gear maps slide to angle)."""
        return self.data.actuator_length[self.actuator_ids].copy()

    def actuator_velocities(self) -> np.ndarray:
        return self.data.actuator_velocity[self.actuator_ids].copy()

    def actuator_efforts(self) -> np.ndarray:
        """Servo torque, N·m (zero when estopped: actuation is off)."""
        if self.estopped:
            return np.zeros(len(self.actuator_ids))
        return self.data.actuator_force[self.actuator_ids].copy()

    def tip_wrenches(self) -> np.ndarray:
        """(n_fingers, 6) force N and torque N·m that contacts with anything but the hand
        itself (objects, the table) exert on each fingertip (distal link), in the
        `<finger>_tip` site frame, torque about the site. Contacts with the hand's own
        links are in ``tip_self_wrenches``."""
        return self._tip_contacts()[0]

    def tip_self_wrenches(self) -> np.ndarray:
        """(n_fingers, 6) like ``tip_wrenches``, from contacts with the hand's own links
        (a fingertip pressing the palm or another finger)."""
        return self._tip_contacts()[1]

    def _tip_contacts(self) -> tuple[np.ndarray, np.ndarray]:
        m, d = self.model, self.data
        external = np.zeros((len(self.tip_sites), 6))
        own = np.zeros_like(external)
        if d.ncon == 0 or len(self.tip_sites) == 0:
            return external, own
        geoms = np.asarray(d.contact.geom)[: d.ncon]
        bodies = m.geom_bodyid[geoms]
        force6 = np.zeros(6)
        for i in np.flatnonzero(np.isin(bodies, self.tip_bodies).any(axis=1)):
            b1, b2 = bodies[i]
            if b1 == b2:
                continue
            mujoco.mj_contactForce(m, d, int(i), force6)
            frame = d.contact.frame[i].reshape(3, 3)  # rows: normal, tangents (world)
            world12 = frame.T @ force6[:3]  # force of geom1 on geom2
            for finger in np.flatnonzero(self.tip_bodies == b1):
                self._add_wrench(external, own, finger, -world12, b2, d.contact.pos[i])
            for finger in np.flatnonzero(self.tip_bodies == b2):
                self._add_wrench(external, own, finger, world12, b1, d.contact.pos[i])
        return external, own

    def _add_wrench(self, external: np.ndarray, own: np.ndarray, finger: int,
                    world: np.ndarray, other: int, pos: np.ndarray) -> None:
        site = self.tip_sites[finger]
        rot = self.data.site_xmat[site].reshape(3, 3)
        arm = pos - self.data.site_xpos[site]
        out = own if self._hand_body[other] else external
        out[finger, :3] += rot.T @ world
        out[finger, 3:] += rot.T @ np.cross(arm, world)

    def object_contact_forces(self, name: str) -> dict[str, float]:
        """Magnitude of the contact force, N, between object `name` and each hand body
        that touches it now (body name -> N)."""
        m, d = self.model, self.data
        obj = self._id(mujoco.mjtObj.mjOBJ_BODY, name)
        out: dict[str, float] = {}
        if d.ncon == 0:
            return out
        bodies = m.geom_bodyid[np.asarray(d.contact.geom)[: d.ncon]]
        force6 = np.zeros(6)
        for i in np.flatnonzero((bodies == obj).any(axis=1)):
            other = int(bodies[i, 1] if bodies[i, 0] == obj else bodies[i, 0])
            if not self._hand_body[other]:
                continue
            mujoco.mj_contactForce(m, d, int(i), force6)
            key = self._body_name(other)
            out[key] = out.get(key, 0.0) + float(np.linalg.norm(force6[:3]))
        return out

    def tip_object_forces(self, name: str) -> np.ndarray:
        """(n_fingers,) contact force magnitude, N, of each fingertip on object `name`."""
        forces = self.object_contact_forces(name)
        return np.array([forces.get(self._body_name(b), 0.0) for b in self.tip_bodies])

    def body_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World position and 3x3 rotation of body `name`."""
        b = self._id(mujoco.mjtObj.mjOBJ_BODY, name)
        return self.data.xpos[b].copy(), self.data.xmat[b].reshape(3, 3).copy()

    def tf_poses(self) -> np.ndarray:
        """(len(tf_frames), 7): each frame in its parent, x y z then quaternion x y z w
        (ROS order): every named body but the drums, then the fingertip sites."""
        d = self.data
        bodies, parents = self._tf_bodies[:, 0], self._tf_bodies[:, 1]
        rot_p = d.xmat[parents].reshape(-1, 3, 3)
        trans = np.einsum("nji,nj->ni", rot_p, d.xpos[bodies] - d.xpos[parents])
        quat = _quat_mul(d.xquat[parents] * [1.0, -1.0, -1.0, -1.0], d.xquat[bodies])
        moving = np.hstack([trans, quat[:, 1:], quat[:, :1]])
        return np.vstack([moving, self._tip_poses])

    def _body_name(self, body: int) -> str:
        return mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, body) or "world"

    def object_position(self, name: str) -> np.ndarray:
        return self.data.xpos[self._id(mujoco.mjtObj.mjOBJ_BODY, name)].copy()

    def site_position(self, name: str) -> np.ndarray:
        return self.data.site_xpos[self._id(mujoco.mjtObj.mjOBJ_SITE, name)].copy()
