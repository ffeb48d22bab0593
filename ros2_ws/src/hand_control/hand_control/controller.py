"""The control law: joint targets in, servo drum angles out, through tendon tensions.

Computed torque on seed 003_9124894946db046b eq. (1):

    tau = M(q) (q''_d + K_d e' + K_p e) + C(q, q') q' + G(q) + tau_mu - tau_c - J^T F + tau_ff

with M, C q' + G, tau_c (return springs and damping) and J from MuJoCo on the
controller's own model copy (`dynamics.HandDynamics`), tau_ff the feed-forward joint
torques of a trajectory point (`JointTrajectoryPoint.effort`: how a grasp squeezes), then
tensions by eq. (2) (`allocation.TendonAllocator`), then drum angles by eq. (3)-(4)
(`actuation.ActuatorMap`), or the pull of a tendon motor. Joints with actuators of their
own (the Pupin wrist and forearm servos) are commanded directly: a position servo its
target, a joint motor the torque the tendons do not give. Which actuator drives what is
read from the model (`transmissions.py`). Mode "pd" is the baseline:
tau = K_p' e + K_d' e' + G(q) - tau_c(q) + tau_ff with fixed gains (the computed-torque
gains times the inertia at q = 0), no inertia, Coriolis, friction or acceleration
feed-forward.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hand_control.actuation import ActuatorMap
from hand_control.allocation import TendonAllocator
from hand_control.dynamics import HandDynamics
from hand_control.finger_groups import finger_problems
from hand_control.transmissions import Transmissions, read_transmissions
from hand_description import HandModel

MODES = ("computed_torque", "pd")
REST_SPEED = 0.05  # rad/s: a reference slower than this rests (friction bands apply)


@dataclass
class ControlOutput:
    servo_positions: np.ndarray  # (n_servos,) rad, within the servo range
    tensions: np.ndarray         # (n_tendons,) N joint side, within [f_min, f_max]
    motor_tensions: np.ndarray   # (n_tendons,) N at the drum (capstan, eq. (4))
    torque: np.ndarray           # (n_joints,) N m wanted
    residual: np.ndarray         # (n_joints,) N m, P f - tau (not reachable by tendons)
    error: np.ndarray            # (n_joints,) rad, q_d - q
    saturated: np.ndarray        # (n_tendons,) bool


def servo_ramp_lag(model: mujoco.MjModel, actuator: int) -> float:
    """Steady lag, s, of a MuJoCo position servo following a ramp: (damping + kv) / kp
    on its joint (the drum's back-EMF damping plus the servo's velocity feedback)."""
    kp = float(model.actuator_gainprm[actuator, 0])
    kv = -float(model.actuator_biasprm[actuator, 2])
    gear = float(model.actuator_gear[actuator, 0])
    joint = int(model.actuator_trnid[actuator, 0])
    damping = float(model.dof_damping[model.jnt_dofadr[joint]])
    return (damping + kv * gear ** 2) / (kp * gear ** 2) if kp > 0 else 0.0


def tension_limits(hand: HandModel, transmissions: Transmissions,
                   max_tension: float | None = None) -> np.ndarray:
    """The most the controller asks of each tendon, N: the hand's rated tension (the one
    tendon limit, hand_description) where it has one, never more than the tendon's
    actuator can pull, nor than `max_tension`; 0 for the passive tendons. ValueError for a
    driven tendon left without a bound."""
    capacity = transmissions.tension_capacity
    rated = float(hand.rated_tension)
    limit = np.minimum(capacity, rated) if rated > 0 else capacity.copy()
    if max_tension is not None:
        limit = np.minimum(limit, float(max_tension))
    limit[transmissions.passive_tendons] = 0.0
    unbounded = [hand.tendon_names[t] for t in transmissions.driven_tendons
                 if not np.isfinite(limit[t])]
    if unbounded:
        raise ValueError(f"tendons {', '.join(unbounded)} have no tension limit: the model "
                         "gives no rated_tension (<numeric name=\"rated_tension\">) and "
                         "their actuators' ctrlrange and forcerange leave the pull unbounded; "
                         "the controller keeps every tension bounded")
    return limit


class TendonController:
    def __init__(self, hand: HandModel, mode: str = "computed_torque",
                 frequency: float = 80.0, damping_ratio: float = 1.0,
                 min_tension: float = 0.2, max_tension: float | None = None,
                 servo_lag: float | None = None, compensate_tip_wrench: bool = False,
                 approach_speed: float = 8.0, lookahead: float = 0.0,
                 approach_lead: float = 0.5, capstan_band: float = 0.05,
                 friction_band: float = 0.005) -> None:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
        if not frequency > 0 or not damping_ratio >= 0:
            raise ValueError("frequency must be > 0 rad/s and damping_ratio >= 0")
        self.hand, self.mode = hand, mode
        # what each actuator drives; refused here, at start, if the controller cannot
        self.transmissions = tr = read_transmissions(hand)
        self.dynamics = HandDynamics(hand, passive_tendons=tr.passive_tendons)
        n = hand.n_joints
        self.kp = np.full(n, float(frequency) ** 2)
        self.kd = np.full(n, 2.0 * damping_ratio * float(frequency))
        self.lower, self.upper = hand.joint_limits[:, 0], hand.joint_limits[:, 1]
        # the one tendon limit is the hand's rated tension: a lower one may be asked for
        f_max = tension_limits(hand, tr, max_tension)
        driven = tr.driven_tendons
        # eq. (15) weights by each driven tendon's limit (the passive ones take no part)
        capacity = np.where(f_max > 0, f_max, np.mean(f_max[driven]) if len(driven) else 1.0)
        self.allocator = TendonAllocator(finger_problems(hand, driven, tr.direct_joints), n,
                                         hand.n_tendons, np.minimum(min_tension, f_max),
                                         f_max, capacity=capacity)
        self.f_max = float(f_max[driven].max()) if len(driven) else 0.0
        m = self.dynamics.model
        # the servo ramp lag of the position servos (a drum's, else a joint's)
        servos = np.concatenate([tr.drum_servos, tr.joint_servos])
        lag = servo_ramp_lag(m, int(servos[0])) if servo_lag is None and len(servos) else (
            servo_lag or 0.0)
        self.actuators = ActuatorMap(hand, servo_lag=lag, transmissions=tr)
        self.compensate_tip_wrench = bool(compensate_tip_wrench)
        if not approach_speed > 0:
            raise ValueError("approach_speed must be > 0 rad/s")
        self.approach_speed = float(approach_speed)
        if not lookahead >= 0:
            raise ValueError("lookahead must be >= 0 s")
        self.lookahead = float(lookahead)
        if not 0.0 <= approach_lead <= 1.0:
            raise ValueError("approach_lead must be in [0, 1]")
        self.approach_lead = float(approach_lead)
        if not (capstan_band >= 0 and friction_band >= 0):
            raise ValueError("capstan_band and friction_band must be >= 0 rad")
        self.capstan_band, self.friction_band = float(capstan_band), float(friction_band)
        self.dynamics.update(np.zeros(n), np.zeros(n))
        self.nominal_inertia = np.diag(self.dynamics.mass_matrix()).copy()
        self._previous: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the last command (no slew limit against it on the next update)."""
        self._previous = None

    def hold(self) -> np.ndarray | None:
        """The last command sent (None before the first)."""
        return None if self._previous is None else self._previous.copy()

    def update(self, q: np.ndarray, qd: np.ndarray, q_d: np.ndarray,
               qd_d: np.ndarray | None = None, qdd_d: np.ndarray | None = None,
               tau_ff: np.ndarray | None = None, tip_wrench: np.ndarray | None = None,
               dt: float = 0.0) -> ControlOutput:
        """One control step. q, qd: measured (must be finite); the rest may hold NaN or
        anything: desired positions are clamped to the joint limits, non-finite desired
        values are replaced by "hold here" (q, 0, 0), and whatever the torques come to,
        the tensions stay within [f_min, f_max] and the drum angles within the servo range."""
        n = self.hand.n_joints
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        if q.shape != (n,) or qd.shape != (n,) or not (np.all(np.isfinite(q))
                                                       and np.all(np.isfinite(qd))):
            raise ValueError("measured joint positions and velocities must be finite, "
                             f"shape ({n},)")
        q_d = _finite_or(q_d, q)
        q_d = np.clip(q_d, self.lower, self.upper)
        qd_d = _finite_or(qd_d, 0.0, n)
        qdd_d = _finite_or(qdd_d, 0.0, n)
        tau_ff = _finite_or(tau_ff, 0.0, n)
        # the error where the joint will be when this command takes effect (transport
        # delay plus the servo's lag): q + lookahead q'
        e, ed = q_d - (q + self.lookahead * qd), qd_d - qd
        # the way each joint is meant to move: along the trajectory and toward the target
        # (which way friction must be overcome, also when the reference is a step). The
        # approach toward the target is at most approach_speed: K_p e + K_d e' written as
        # K_d (q'_d + (K_p/K_d) e - q'), with the catch-up speed (K_p/K_d) e saturated, so
        # a large error is closed at a speed the drums can wind (5 rad/s servos) instead
        # of asking for a tension the slew limit only delivers late, then overshoots with.
        catch_up = np.clip(self.kp / np.maximum(self.kd, 1e-9) * e, -self.approach_speed,
                           self.approach_speed)
        toward = qd_d + catch_up
        # which way the cables slide, for the capstan factor e^(+-mu alpha) of eq. (4):
        # along the trajectory, and toward the target only for the part of the error
        # beyond capstan_band. The factor is a relay (x1.38 / x0.72 at a 2.3 rad wrap,
        # a 0.2 rad drum jump on a 10 N flexor); switched by the sign of a small error it
        # kept a held posture in a +-2 deg limit cycle (drums swinging at the servos'
        # torque limit) 3 deg off target. Inside the band the cable rests, and the
        # mean (factor 1) is right for a cable held by static friction. The joints'
        # Coulomb friction likewise, inside friction_band (smaller: 2 mN m against the
        # capstan jump of ~30 mN m).
        # Only where the reference rests (|q'_d| < REST_SPEED): along a trajectory the
        # cables slide anyway, and there the band made a finger start closing ~50 ms late.
        resting = np.abs(qd_d) < REST_SPEED
        slide = qd_d + self._catch_up(e, np.where(resting, self.capstan_band, 0.0))
        rub = qd_d + self._catch_up(e, np.where(resting, self.friction_band, 0.0))
        dyn = self.dynamics
        if self.mode == "computed_torque":
            # Coriolis at the desired velocity (feed-forward, free of the loop delay);
            # tau_c = return springs at q and joint damping at the measured velocity
            dyn.update(q, qd_d)
            tau = (dyn.mass_matrix() @ (qdd_d + self.kd * (toward - qd)) + dyn.bias()
                   - dyn.spring() - dyn.damping(qd) + dyn.friction(rub) + tau_ff)
        else:
            dyn.update(q, np.zeros(n))  # bias at rest = G(q); passive at rest = springs
            tau = (self.nominal_inertia * (self.kp * e + self.kd * ed) + dyn.bias()
                   - dyn.passive() + tau_ff)
        if self.compensate_tip_wrench and tip_wrench is not None:
            tau = tau - dyn.external_torque(tip_wrench)
        # the drums lead (servo lag) by the trajectory's speed and approach_lead of the
        # catch-up speed: a step has no trajectory speed, and without the lead each drum
        # trails the cable it must wind by the servo's lag, so a pip or dip flexor's spring
        # loses ~1 N of its ~5 N while the joint moves (all of the torque that moves it:
        # with its flexors on the palm side the pip/dip step is spring- and friction-bound)
        lead = qd_d + self.approach_lead * catch_up if self.mode == "computed_torque" else qd_d
        return self._actuate(q, q_d, lead, slide if self.mode == "computed_torque" else
                             qd_d, tau, e, dt)

    def _catch_up(self, e: np.ndarray, band: np.ndarray | float) -> np.ndarray:
        """The catch-up speed of the part of the error e beyond +-band, rad/s."""
        beyond = np.sign(e) * np.maximum(np.abs(e) - band, 0.0)
        return np.clip(self.kp / np.maximum(self.kd, 1e-9) * beyond, -self.approach_speed,
                       self.approach_speed)

    def _actuate(self, q: np.ndarray, q_d: np.ndarray, qd_d: np.ndarray, toward: np.ndarray,
                 tau: np.ndarray, e: np.ndarray, dt: float) -> ControlOutput:
        hand, act = self.hand, self.actuators
        command = np.zeros(len(hand.servo_names))
        if self._previous is not None:
            command[:] = self._previous
        tr = act.transmissions
        tensions = motor = np.zeros(hand.n_tendons)
        residual = np.zeros(hand.n_joints)
        saturated = np.zeros(hand.n_tendons, dtype=bool)
        tendon_torque = np.zeros(hand.n_joints)
        if len(tr.driven_tendons):
            P = hand.P(q)
            alloc = self.allocator.solve(P, tau)
            tensions, residual, saturated = alloc.tensions, alloc.residual, alloc.saturated
            # rate of delta_h wanted, m/s (pull-in > 0): along the trajectory, and toward
            # the target for the direction friction acts in
            speed = P.T @ qd_d
            motor = act.motor_tension(tensions, P.T @ toward, q)
            # each drum at its own radius (hand.drum_radius is 0 where drums differ)
            command[tr.drum_servos] = act.drum_angles(motor, q,
                                                      speed[tr.drum_tendons] / tr.drum_radius)
            command[tr.tendon_motors] = act.tendon_motor_controls(motor)
            tendon_torque = P @ tensions
        j = tr.servo_joints
        command[tr.joint_servos] = q_d[j] + act.servo_lag * qd_d[j]
        command[tr.joint_motors] = act.joint_motor_controls(tau - tendon_torque)
        command = act.limit(command, self._previous, dt)
        self._previous = command
        return ControlOutput(command, tensions, motor, tau, residual, e, saturated)


def _finite_or(values: np.ndarray | None, fallback: np.ndarray | float,
               n: int | None = None) -> np.ndarray:
    if values is None:
        return np.broadcast_to(np.asarray(fallback, dtype=float), (n,)).copy() if n else \
            np.array(fallback, dtype=float)
    v = np.array(values, dtype=float).reshape(-1)
    fb = np.broadcast_to(np.asarray(fallback, dtype=float), v.shape)
    return np.where(np.isfinite(v), v, fb)
