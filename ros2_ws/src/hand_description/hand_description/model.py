"""HandModel: names, limits, files and tendon geometry, all computed from the MJCF itself."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import mujoco
import numpy as np

from .parameters import HandParameters
from .routing import Crossing, CrossingWraps, tendon_crossings

_TIP_SUFFIX = "_tip"
_DRUM_SUFFIX = "_drum"


def _names(model: mujoco.MjModel, obj: mujoco.mjtObj, count: int) -> list[str]:
    return [mujoco.mj_id2name(model, obj, i) or f"{obj.name}_{i}" for i in range(count)]


def _custom_text(model: mujoco.MjModel, name: str) -> list[str] | None:
    tid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, name)
    if tid < 0:
        return None
    adr, size = model.text_adr[tid], model.text_size[tid]
    raw = bytes(model.text_data[adr:adr + size]).split(b"\0")[0]
    return raw.decode().split()


def _custom_number(model: mujoco.MjModel, name: str, default: float) -> float:
    nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    return float(model.numeric_data[model.numeric_adr[nid]]) if nid >= 0 else default


def _drum_joints(model: mujoco.MjModel) -> dict[int, int]:
    """tendon id -> slide joint id of the body holding the tendon's first site."""
    out = {}
    for t in range(model.ntendon):
        adr = model.tendon_adr[t]
        if int(model.wrap_type[adr]) != int(mujoco.mjtWrap.mjWRAP_SITE):
            continue
        body = model.site_bodyid[model.wrap_objid[adr]]
        for j in range(model.body_jntadr[body], model.body_jntadr[body] + model.body_jntnum[body]):
            if int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_SLIDE):
                out[t] = j
    return out


def tendon_jacobian(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Dense dL/dqvel, (ntendon, nv); MuJoCo 4 stores ten_J sparse (structure in the model)."""
    if not hasattr(model, "ten_J_rownnz"):  # MuJoCo 3: dense
        return data.ten_J.reshape(model.ntendon, model.nv)
    jac = np.zeros((model.ntendon, model.nv))
    for t in range(model.ntendon):
        adr, nnz = model.ten_J_rowadr[t], model.ten_J_rownnz[t]
        jac[t, model.ten_J_colind[adr:adr + nnz]] = data.ten_J[adr:adr + nnz]
    return jac


class HandModel:
    """One hand: names in the fixed joint order, limits, generated files and tendon geometry.

    Geometry (tip positions, delta_h, P, alpha) is evaluated with MuJoCo on a private
    MjData, so it is exactly what the simulator sees. Not thread-safe (one MjData).
    """

    def __init__(self, mjcf_path: str | Path, scene_path: str | Path | None = None,
                 urdf_path: str | Path | None = None,
                 parameters: HandParameters | None = None) -> None:
        self.mjcf_path = Path(mjcf_path)
        self.scene_path = Path(scene_path) if scene_path else None
        self.urdf_path = Path(urdf_path) if urdf_path else None
        self.parameters = parameters
        self._model = mujoco.MjModel.from_xml_path(str(self.mjcf_path))
        self._data = mujoco.MjData(self._model)
        model_name = bytes(self._model.names).split(b"\0")[0].decode()
        self.name: str = parameters.name if parameters else (model_name or self.mjcf_path.stem)
        self._read_names()
        self._read_constants()

    # -- construction -------------------------------------------------------------------
    @classmethod
    def from_mjcf(cls, path: str | Path, scene_path: str | Path | None = None,
                  urdf_path: str | Path | None = None) -> HandModel:
        """Describe any MJCF hand: names from its joints, tendons and actuators."""
        return cls(path, scene_path, urdf_path)

    def _read_names(self) -> None:
        m = self._model
        drums = _drum_joints(m)
        drum_ids = set(drums.values())
        all_joints = _names(m, mujoco.mjtObj.mjOBJ_JOINT, m.njnt)
        candidates = [all_joints[j] for j in range(m.njnt)
                      if int(m.jnt_type[j]) in (int(mujoco.mjtJoint.mjJNT_HINGE),
                                                int(mujoco.mjtJoint.mjJNT_SLIDE))
                      and j not in drum_ids and not all_joints[j].endswith(_DRUM_SUFFIX)]
        order = _custom_text(m, "hand_joint_names")
        self.joint_names: list[str] = order if order else candidates
        self.tendon_names: list[str] = _names(m, mujoco.mjtObj.mjOBJ_TENDON, m.ntendon)
        self.servo_names: list[str] = _names(m, mujoco.mjtObj.mjOBJ_ACTUATOR, m.nu)
        sites = _names(m, mujoco.mjtObj.mjOBJ_SITE, m.nsite)
        fingers = _custom_text(m, "hand_finger_names")
        self.finger_names: list[str] = fingers if fingers else [
            s.removesuffix(_TIP_SUFFIX) for s in sites if s.endswith(_TIP_SUFFIX)]
        self.tip_site_names = [f"{f}{_TIP_SUFFIX}" for f in self.finger_names]
        self.marker_names: list[str] = _custom_text(m, "hand_marker_names") or []
        jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in self.joint_names]
        if min(jid, default=0) < 0:
            raise ValueError(f"{self.mjcf_path}: joint order names a joint the model lacks")
        self._jid = np.array(jid, dtype=int)
        self.qpos_index = m.jnt_qposadr[self._jid].copy()
        self.dof_index = m.jnt_dofadr[self._jid].copy()
        self.joint_limits = m.jnt_range[self._jid].copy()
        unlimited = ~m.jnt_limited[self._jid].astype(bool)
        self.joint_limits[unlimited] = (-np.inf, np.inf)
        self.drum_joint_names = [all_joints[drums[t]] if t in drums else ""
                                 for t in range(m.ntendon)]
        self.drum_qpos_index = np.array([m.jnt_qposadr[drums[t]] if t in drums else -1
                                         for t in range(m.ntendon)], dtype=int)
        self._tip_sid = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, s)
                                  for s in self.tip_site_names], dtype=int)
        fid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "forearm")
        self._forearm_bid = fid if fid >= 0 else 1 if m.nbody > 1 else 0

    def _read_constants(self) -> None:
        m = self._model
        # per servo: gear (1/r_w on a drum slide, 1 on a joint), torque limit
        self.actuator_gear: np.ndarray = m.actuator_gear[:, 0].copy()
        limited = m.actuator_forcelimited.astype(bool)
        self.actuator_torque_limit: np.ndarray = np.where(
            limited, np.max(np.abs(m.actuator_forcerange), axis=1), np.inf)
        # per tendon: series-spring stiffness and the radius of the drum that winds it
        self.tendon_stiffness: np.ndarray = m.tendon_stiffness.copy()
        self.tendon_drum_radius: np.ndarray = np.zeros(m.ntendon)
        drum_ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) if n else -1
                    for n in self.drum_joint_names]
        on_joint = m.actuator_trntype == mujoco.mjtTrn.mjTRN_JOINT
        for t, j in enumerate(drum_ids):
            servo = np.flatnonzero(on_joint & (m.actuator_trnid[:, 0] == j)) if j >= 0 else []
            if len(servo) and m.actuator_gear[servo[0], 0] > 0:
                self.tendon_drum_radius[t] = 1.0 / m.actuator_gear[servo[0], 0]
        self.tendon_servo_torque: np.ndarray = np.array([
            self.actuator_torque_limit[np.flatnonzero(on_joint & (m.actuator_trnid[:, 0] == j))[0]]
            if j >= 0 and np.any(on_joint & (m.actuator_trnid[:, 0] == j)) else np.inf
            for j in drum_ids])
        # Scalars (kept for callers written when every tendon was alike): the preset's
        # value, else the per-tendon value when all tendons share it.
        def uniform(values: np.ndarray, fallback: float) -> float:
            v = values[np.isfinite(values) & (values > 0)]
            return float(v[0]) if len(v) and np.allclose(v, v[0]) else fallback
        torque = float(np.max(np.abs(m.actuator_forcerange))) if m.nu else 0.0
        self.spring_stiffness: float = _custom_number(
            m, "spring_stiffness", uniform(self.tendon_stiffness, 0.0))
        self.drum_radius: float = _custom_number(
            m, "drum_radius", uniform(self.tendon_drum_radius, 0.0))
        self.servo_torque: float = _custom_number(m, "servo_torque", torque)
        # Where the model gives no rating: the least pull any drum servo's torque limit gives
        # at its own drum (drums may differ, then the scalar drum_radius is 0); 0 (no
        # rating) where no tendon is wound on a torque-limited drum.
        wound = (self.tendon_drum_radius > 0) & np.isfinite(self.tendon_servo_torque)
        drum_rating = self.tendon_servo_torque[wound] / self.tendon_drum_radius[wound]
        self.rated_tension: float = _custom_number(
            m, "rated_tension", float(drum_rating.min()) if len(drum_rating) else 0.0)
        # The one tendon tension limit: every consumer (controller clamp, sim set-point
        # limit, bridge command clamp, `hand grasp`, URDF effort) reads rated_tension; this
        # name stays for callers that asked for "the most a controller may ask".
        self.max_tendon_tension: float = self.rated_tension
        self.servo_speed: float = _custom_number(m, "servo_speed", 5.00)  # seed 003 default
        # Capstan friction mu at the places a cable slides, only where the model asks for it
        # (the tendon presets write seed 003's 0.14 into their MJCF): another hand's guides
        # are its own business, and MuJoCo applies any tendon frictionloss it gives.
        self.pulley_friction: float = _custom_number(m, "pulley_friction", 0.0)
        self.joint_friction: float = _custom_number(m, "joint_friction", 0.1)  # seed 001
        self.tendon_slack_length: np.ndarray = m.tendon_lengthspring[:, 1].copy()
        self.ctrl_range: np.ndarray = m.actuator_ctrlrange.copy()
        self.joint_stiffness = m.jnt_stiffness[self._jid].copy()
        self.joint_springref = m.qpos_spring[self.qpos_index].copy()
        self.joint_damping = m.dof_damping[self.dof_index].copy()
        self.joint_frictionloss = m.dof_frictionloss[self.dof_index].copy()
        self.mass: float = float(m.body_mass.sum())
        # where each cable slides (capstan friction, seed 003 eq. (4))
        self.crossings: list[Crossing] = tendon_crossings(m)
        self.crossing_names: list[str] = [c.name for c in self.crossings]
        self.crossing_tendon: np.ndarray = np.array([c.tendon for c in self.crossings],
                                                    dtype=int)
        self._wraps = CrossingWraps(m, self.crossings)

    # -- files and models ----------------------------------------------------------------
    def make_model(self, scene: bool = False) -> mujoco.MjModel:
        """A fresh MjModel of the hand (or of the scene with table, lights and camera)."""
        if scene and self.scene_path is None:
            raise ValueError(f"hand {self.name!r} has no scene file")
        path = self.scene_path if scene else self.mjcf_path
        return mujoco.MjModel.from_xml_path(str(path))

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def n_tendons(self) -> int:
        return len(self.tendon_names)

    @property
    def palm_normal(self) -> np.ndarray:
        """Palm normal in the forearm frame at q = 0 (the palm faces +z)."""
        return self._site_frame("palm_center")[1][:, 2]

    @property
    def palm_center(self) -> np.ndarray:
        """Centre of the palm surface in the forearm frame at q = 0, m."""
        return self._site_frame("palm_center")[0]

    # -- geometry ------------------------------------------------------------------------
    def _pose(self, q: np.ndarray | None) -> None:
        """Set the hand joints to q (drums at 0) and compute kinematics and tendons."""
        m, d = self._model, self._data
        d.qpos[:] = m.qpos0
        if q is not None:
            q = np.asarray(q, dtype=float)
            if q.shape != (self.n_joints,):
                raise ValueError(f"q must have shape ({self.n_joints},), got {q.shape}")
            d.qpos[self.qpos_index] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_tendon(m, d)

    def _to_forearm(self, points: np.ndarray) -> np.ndarray:
        d = self._data
        origin, rot = d.xpos[self._forearm_bid], d.xmat[self._forearm_bid].reshape(3, 3)
        return (points - origin) @ rot

    def _site_frame(self, site: str) -> tuple[np.ndarray, np.ndarray]:
        sid = mujoco.mj_name2id(self._model, mujoco.mjtObj.mjOBJ_SITE, site)
        if sid < 0:
            raise ValueError(f"hand {self.name!r} has no site {site!r}")
        self._pose(None)
        rot = self._data.xmat[self._forearm_bid].reshape(3, 3)
        return (self._to_forearm(self._data.site_xpos[sid]),
                rot.T @ self._data.site_xmat[sid].reshape(3, 3))

    def tip_positions(self, q: np.ndarray) -> np.ndarray:
        """Fingertip contact points ``<finger>_tip``, (n_fingers, 3) m, forearm frame."""
        self._pose(q)
        return self._to_forearm(self._data.site_xpos[self._tip_sid])

    def site_positions(self, q: np.ndarray, sites: list[str]) -> np.ndarray:
        """Any sites (e.g. marker_names), (len(sites), 3) m, forearm frame."""
        ids = [mujoco.mj_name2id(self._model, mujoco.mjtObj.mjOBJ_SITE, s) for s in sites]
        if min(ids, default=0) < 0:
            raise ValueError(f"unknown site in {sites}")
        self._pose(q)
        return self._to_forearm(self._data.site_xpos[ids])

    def tendon_lengths(self, q: np.ndarray | None = None) -> np.ndarray:
        """MuJoCo path length of each tendon with the drums at 0, m."""
        self._pose(q)
        return self._data.ten_length.copy()

    def delta_h(self, q: np.ndarray) -> np.ndarray:
        """Tendon excursion, m: cable pulled in relative to q = 0 (positive on flexion)."""
        return self.tendon_lengths(None) - self.tendon_lengths(q)

    def P(self, q: np.ndarray) -> np.ndarray:
        """Coupling matrix of seed 003 eq. (2), tau = P f: -dL/dq^T, (n_joints, n_tendons)."""
        self._pose(q)
        return -tendon_jacobian(self._model, self._data)[:, self.dof_index].T.copy()

    def gravity_torques(self, q: np.ndarray) -> np.ndarray:
        """G(q) of seed 003 eq. (1): the joint torque that holds the hand still against
        gravity at posture q (drums at 0, at rest), N*m per joint. MuJoCo's inverse
        dynamics with zero velocity and acceleration, so it is the simulator's gravity."""
        self._pose(q)
        bias = np.zeros(self._model.nv)
        self._data.qvel[:] = 0.0
        mujoco.mj_comVel(self._model, self._data)  # at rest: no Coriolis term left in C q'
        mujoco.mj_rne(self._model, self._data, 0, bias)
        return bias[self.dof_index].copy()

    def alpha(self, q: np.ndarray) -> np.ndarray:
        """Wrap angle on each tendon's own driving pulley, rad, where the cable is anchored
        and wound (it unwinds there, it does not slide: no capstan loss; see
        ``sliding_wrap`` for the angle eq. (4) applies to)."""
        self._pose(q)
        m, d = self._model, self._data
        objs, pts = d.wrap_obj.reshape(-1), d.wrap_xpos.reshape(-1, 3)
        out = np.zeros(m.ntendon)
        for t in range(m.ntendon):
            adr, num = d.ten_wrapadr[t], d.ten_wrapnum[t]
            for i in range(adr, adr + num - 1):
                g = objs[i]
                if g >= 0 and objs[i + 1] == g:
                    out[t] += self._arc(g, pts[i], pts[i + 1])
        return out

    def crossing_wraps(self, q: np.ndarray) -> np.ndarray:
        """Wrap angle at each crossing (``crossing_names``: where a cable slides over a
        guide or a joint it crosses), rad, drums at 0."""
        self._pose(q)
        return self._wraps(self._data)

    def sliding_wrap(self, q: np.ndarray) -> np.ndarray:
        """Total wrap angle where each tendon's cable slides, rad (n_tendons): the alpha
        of eq. (4) between the drum and the anchor, so a tension T at the drum arrives
        as T e^(-mu alpha) when the cable is pulled in, T e^(mu alpha) when paid out."""
        return np.bincount(self.crossing_tendon, weights=self.crossing_wraps(q),
                           minlength=self._model.ntendon)

    def _arc(self, geom: int, p1: np.ndarray, p2: np.ndarray) -> float:
        centre = self._data.geom_xpos[geom]
        axis = self._data.geom_xmat[geom].reshape(3, 3)[:, 2]
        a, b = p1 - centre, p2 - centre
        a, b = a - axis * (a @ axis), b - axis * (b @ axis)
        return float(np.arctan2(np.linalg.norm(np.cross(a, b)), a @ b))

    # -- series spring (seed 003 eq. (3)) --------------------------------------------------
    def tendon_tension(self, drum_angle: np.ndarray, q: np.ndarray) -> np.ndarray:
        """f = k * max(0, r_w * theta - delta_h(q)), N, per tendon: the spring only pulls."""
        r, k = self._per_tendon_spring()
        stretch = r * np.asarray(drum_angle, dtype=float) - self.delta_h(q)
        return k * np.maximum(stretch, 0.0)

    def drum_angle_for_tension(self, tension: np.ndarray, q: np.ndarray,
                               tendons: Sequence[int] | None = None) -> np.ndarray:
        """Drum angle theta, rad, that gives tension f >= 0 at posture q, per tendon (every
        tendon, or the tendon indices ``tendons``, which ``tension`` is then given for).
        A tendon with no drum or no series spring has no such angle: ValueError."""
        r, k = self._per_tendon_spring()
        index = np.arange(self.n_tendons) if tendons is None else np.asarray(tendons, dtype=int)
        r, k = r[index], k[index]
        if np.any(r <= 0) or np.any(k <= 0):
            names = [self.tendon_names[t] for t in index[(r <= 0) | (k <= 0)]]
            raise ValueError(f"tendons {', '.join(names)} are not wound on a servo drum "
                             "through a series spring (drum radius or stiffness 0): no drum "
                             "angle sets their tension")
        f = np.maximum(np.asarray(tension, dtype=float), 0.0)
        return (f / k + self.delta_h(q)[index]) / r

    def _per_tendon_spring(self) -> tuple[np.ndarray, np.ndarray]:
        r = np.where(self.tendon_drum_radius > 0, self.tendon_drum_radius, self.drum_radius)
        k = np.where(self.tendon_stiffness > 0, self.tendon_stiffness, self.spring_stiffness)
        return r, k

    def __repr__(self) -> str:
        return (f"HandModel({self.name!r}, joints={self.n_joints}, tendons={self.n_tendons}, "
                f"servos={len(self.servo_names)}, mjcf={str(self.mjcf_path)!r})")
