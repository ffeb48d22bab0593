"""What each actuator of a hand drives, read from the model's own transmissions.

The controller turns joint torques into actuator commands, and how depends on what each
actuator moves (MuJoCo's ``actuator_trntype``, ``actuator_trnid``, ``actuator_gear``), not
on its name or its place in the list:

* a *drum servo*: a position servo on the slide joint of a tendon's drum (the Pupin hand,
  seed 003_9124894946db046b Fig. 4a): its command is the drum angle that stretches the
  tendon's series spring to the tension wanted (eq. (3));
* a *tendon motor*: a force actuator on a tendon: its command is the tension itself
  (the tendon is pulled by -gear * gain * ctrl, N);
* a *joint servo*: a position servo on a hand joint (the Pupin wrist): the joint target;
* a *joint motor*: a force actuator on a hand joint: the joint torque the tendons do not
  give (gear * gain * ctrl, N m).

A tendon no actuator pulls is passive (an elastic extensor, a coupling): the controller
leaves it out of the allocation and its model keeps the tendon's spring, as it keeps the
joints' return springs. Anything else is refused with a ValueError that names the
actuator, when the controller is built (not on its first joint state).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hand_description import HandModel

_KINDS = ("drum servo", "tendon motor", "joint servo", "joint motor")


@dataclass(frozen=True)
class Transmissions:
    """Index arrays per kind: the actuator (servo index), what it drives (tendon or joint
    index in the hand's order) and its scale."""

    n_servos: int
    n_tendons: int
    drum_servos: np.ndarray
    drum_tendons: np.ndarray
    drum_radius: np.ndarray      # m, per drum servo: 1 / gear
    tendon_motors: np.ndarray
    motor_tendons: np.ndarray
    pull_per_ctrl: np.ndarray    # N of pull per unit of control: -gear * gain
    joint_servos: np.ndarray
    servo_joints: np.ndarray
    joint_motors: np.ndarray
    motor_joints: np.ndarray
    torque_per_ctrl: np.ndarray  # N m per unit of control: gear * gain
    tension_capacity: np.ndarray  # per tendon: the most its actuator pulls, N (inf: unbounded)

    @property
    def driven_tendons(self) -> np.ndarray:
        """Tendons an actuator pulls, ascending."""
        return np.sort(np.concatenate([self.drum_tendons, self.motor_tendons]))

    @property
    def passive_tendons(self) -> np.ndarray:
        return np.setdiff1d(np.arange(self.n_tendons), self.driven_tendons)

    @property
    def direct_joints(self) -> np.ndarray:
        """Joints an actuator turns directly, ascending."""
        return np.sort(np.concatenate([self.servo_joints, self.motor_joints]))

    @property
    def position_servos(self) -> np.ndarray:
        """(n_servos,) bool: commanded by angle (slew limited), not by force."""
        out = np.zeros(self.n_servos, dtype=bool)
        out[self.drum_servos] = True
        out[self.joint_servos] = True
        return out


def _is_force(m: mujoco.MjModel, a: int) -> bool:
    """force = gain * ctrl (MuJoCo's motor)."""
    return (int(m.actuator_gaintype[a]) == int(mujoco.mjtGain.mjGAIN_FIXED)
            and int(m.actuator_biastype[a]) == int(mujoco.mjtBias.mjBIAS_NONE))


def _is_position(m: mujoco.MjModel, a: int) -> bool:
    """force = kp (ctrl - length) - kv velocity (MuJoCo's position servo)."""
    kp = float(m.actuator_gainprm[a, 0])
    bias = m.actuator_biasprm[a]
    return (int(m.actuator_gaintype[a]) == int(mujoco.mjtGain.mjGAIN_FIXED)
            and int(m.actuator_biastype[a]) == int(mujoco.mjtBias.mjBIAS_AFFINE)
            and kp > 0 and bias[0] == 0.0 and bias[1] == -kp)


def _force_range(m: mujoco.MjModel, a: int, gain: float) -> tuple[float, float]:
    """The actuator force a force actuator can give, N (or N m): gain * ctrlrange within
    forcerange, each where limited."""
    lo, hi = -np.inf, np.inf
    if m.actuator_ctrllimited[a]:
        ends = sorted(gain * m.actuator_ctrlrange[a])
        lo, hi = ends
    if m.actuator_forcelimited[a]:
        lo, hi = max(lo, m.actuator_forcerange[a, 0]), min(hi, m.actuator_forcerange[a, 1])
    return float(lo), float(hi)


def read_transmissions(hand: HandModel) -> Transmissions:
    """The actuators of ``hand`` by kind; ValueError for one the controller cannot drive."""
    m = hand.make_model()
    names, joints = hand.servo_names, hand.joint_names
    joint_index = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n): i
                   for i, n in enumerate(joints)}
    drum_of = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n): t
               for t, n in enumerate(hand.drum_joint_names) if n}
    tendon_index = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, n): t
                    for t, n in enumerate(hand.tendon_names)}
    rows: dict[str, list[tuple[int, int, float]]] = {k: [] for k in _KINDS}
    capacity = np.zeros(hand.n_tendons)
    taken: dict[tuple[str, int], str] = {}

    def refuse(a: int, why: str) -> ValueError:
        return ValueError(f"the controller cannot drive actuator '{names[a]}': {why}. It "
                          "drives position servos on tendon drums or hand joints, and "
                          "force actuators (motors) on tendons or hand joints")

    for a in range(m.nu):
        if int(m.actuator_dyntype[a]) != int(mujoco.mjtDyn.mjDYN_NONE):
            raise refuse(a, "it has activation dynamics (a muscle, filter or integrator), "
                         "so no control sets its force or position at once")
        trn, target = int(m.actuator_trntype[a]), int(m.actuator_trnid[a, 0])
        gear, gain = float(m.actuator_gear[a, 0]), float(m.actuator_gainprm[a, 0])
        if trn == int(mujoco.mjtTrn.mjTRN_TENDON) and target in tendon_index:
            if not _is_force(m, a):
                raise refuse(a, f"it is no force actuator on tendon "
                             f"'{hand.tendon_names[tendon_index[target]]}' (a position or "
                             "velocity servo sets the tendon's length or speed, not its "
                             "tension)")
            t = tendon_index[target]
            lo, hi = _force_range(m, a, gain)
            pull = max(-gear * lo, -gear * hi)  # a pull shortens: -gear * force
            if not (gear * gain != 0 and pull > 0):
                raise refuse(a, f"it cannot pull tendon '{hand.tendon_names[t]}' (its "
                             "force range only pushes)")
            kind, what, scale, capacity[t] = "tendon motor", t, -gear * gain, pull
        elif trn == int(mujoco.mjtTrn.mjTRN_JOINT) and target in drum_of:
            t = drum_of[target]
            if not _is_position(m, a) or gear <= 0:
                raise refuse(a, f"it turns the drum of tendon '{hand.tendon_names[t]}' "
                             "but is no position servo with a positive gear (the drum "
                             "angle sets the tension through the series spring)")
            if not hand.tendon_stiffness[t] > 0:
                raise refuse(a, f"tendon '{hand.tendon_names[t]}' on its drum has no "
                             "series spring (stiffness 0): no drum angle sets a tension")
            torque = np.max(np.abs(m.actuator_forcerange[a])) if m.actuator_forcelimited[a] \
                else np.inf
            kind, what, scale = "drum servo", t, 1.0 / gear  # scale: drum radius, m
            capacity[t] = torque / scale
        elif trn == int(mujoco.mjtTrn.mjTRN_JOINT) and target in joint_index:
            j = joint_index[target]
            if _is_position(m, a):
                kind, what, scale = "joint servo", j, 1.0
            elif _is_force(m, a) and gear * gain != 0:
                kind, what, scale = "joint motor", j, gear * gain
            else:
                raise refuse(a, f"it is neither a position servo nor a force actuator on "
                             f"joint '{joints[j]}'")
        else:
            kinds = {int(v): k.removeprefix("mjTRN_").lower()
                     for k, v in mujoco.mjtTrn.__members__.items()}
            raise refuse(a, f"its {kinds.get(trn, trn)} transmission moves none of the "
                         "hand's tendons, drums or joints")
        drives = ("tendon", what) if kind in ("drum servo", "tendon motor") else ("joint", what)
        if drives in taken:
            label = hand.tendon_names[what] if drives[0] == "tendon" else joints[what]
            raise refuse(a, f"{drives[0]} '{label}' is already driven by '{taken[drives]}'")
        taken[drives] = names[a]
        rows[kind].append((a, what, scale))

    def cols(kind: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r = rows[kind]
        return (np.array([x[0] for x in r], dtype=int), np.array([x[1] for x in r], dtype=int),
                np.array([x[2] for x in r], dtype=float))

    drum, motor, servo, torque = (cols(kind) for kind in _KINDS)
    return Transmissions(
        n_servos=m.nu, n_tendons=hand.n_tendons,
        drum_servos=drum[0], drum_tendons=drum[1], drum_radius=drum[2],
        tendon_motors=motor[0], motor_tendons=motor[1], pull_per_ctrl=motor[2],
        joint_servos=servo[0], servo_joints=servo[1],
        joint_motors=torque[0], motor_joints=torque[1], torque_per_ctrl=torque[2],
        tension_capacity=capacity)
