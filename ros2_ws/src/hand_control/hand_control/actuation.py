"""Actuator side, seed 003_9124894946db046b eq. (3) and (4): joint-side tendon tension ->
motor-side tension (capstan friction over the pulleys) -> drum angle through the series
spring (or the pull of a tendon motor), clamped to the servo range and slew rate. Which
actuator drives what comes from the model (`transmissions.py`)."""

from __future__ import annotations

import numpy as np

from hand_control.transmissions import Transmissions, read_transmissions
from hand_description import HandModel


class ActuatorMap:
    """Actuator commands for wanted tensions and joint targets: drum angles, tendon motor
    controls, joint servo angles (the Pupin wrist) and joint motor torques.

    Capstan, eq. (4): a tendon sliding over its pulleys (total wrap alpha, friction mu)
    loses a factor e^(mu alpha) between motor and joint, so the motor side must pull
    f e^(+mu alpha) while the cable is pulled in and only f e^(-mu alpha) while it pays
    out. The direction is the sign of the wanted tendon speed P^T q'_d (rate of delta_h),
    blended smoothly over `slide_speed` so a resting tendon gets the mean (factor 1).

    alpha is where the cable slides (HandModel.sliding_wrap: the guides and joints it
    crosses; the driving pulley it is wound on does not slide), evaluated every update.
    """

    def __init__(self, hand: HandModel, servo_lag: float = 0.0, slide_speed: float = 5e-3,
                 compensate_friction: bool = True,
                 transmissions: Transmissions | None = None) -> None:
        self.hand = hand
        self.mu = hand.pulley_friction
        self.servo_lag = float(servo_lag)
        self.slide_speed = float(slide_speed)
        n_t = hand.n_tendons
        # which servo drives what (ValueError for an actuator the controller cannot drive)
        self.transmissions = read_transmissions(hand) if transmissions is None else transmissions
        model = hand.make_model()
        limited = model.actuator_ctrllimited.astype(bool)  # an unlimited range reads 0 0
        self.lower = np.where(limited, hand.ctrl_range[:, 0], -np.inf)
        self.upper = np.where(limited, hand.ctrl_range[:, 1], np.inf)
        self.slewed = self.transmissions.position_servos  # angles, not forces, are slewed
        # the model's constant tendon friction (MJCF frictionloss, N), also overcome
        self.tendon_friction = model.tendon_frictionloss.copy() if compensate_friction else \
            np.zeros(n_t)

    def wrap_angles(self, q: np.ndarray) -> np.ndarray:
        """Sliding wrap angle of each tendon at q, rad (the alpha of eq. (4))."""
        return self.hand.sliding_wrap(q)

    def motor_tension(self, joint_tension: np.ndarray, tendon_speed: np.ndarray,
                      q: np.ndarray) -> np.ndarray:
        """Motor-side tension for a joint-side tension, eq. (4) with the slide direction."""
        direction = np.tanh(np.asarray(tendon_speed) / self.slide_speed)
        capstan = joint_tension * np.exp(self.mu * self.wrap_angles(q) * direction)
        return np.maximum(capstan + self.tendon_friction * direction, 0.0)

    def drum_angles(self, motor_tension: np.ndarray, q: np.ndarray,
                    drum_rate: np.ndarray | None = None) -> np.ndarray:
        """Drum angle, rad, of each drum servo (``transmissions.drum_servos``) that stretches
        its tendon's series spring to `motor_tension` (per tendon, all of them) at q
        (HandModel.drum_angle_for_tension), led by servo_lag * drum_rate (per drum) to make
        up for the position servo's ramp lag."""
        tendons = self.transmissions.drum_tendons
        theta = self.hand.drum_angle_for_tension(np.asarray(motor_tension)[tendons], q, tendons)
        if drum_rate is not None and self.servo_lag:
            theta = theta + self.servo_lag * np.nan_to_num(drum_rate)
        return theta

    def tendon_motor_controls(self, motor_tension: np.ndarray) -> np.ndarray:
        """Control of each tendon motor (``transmissions.tendon_motors``) that pulls its
        tendon with `motor_tension` (per tendon, all of them), N."""
        tr = self.transmissions
        return np.asarray(motor_tension)[tr.motor_tendons] / tr.pull_per_ctrl

    def joint_motor_controls(self, torque: np.ndarray) -> np.ndarray:
        """Control of each joint motor (``transmissions.joint_motors``) that gives its joint
        `torque` (per joint, all of them), N m."""
        tr = self.transmissions
        return np.asarray(torque)[tr.motor_joints] / tr.torque_per_ctrl

    def limit(self, command: np.ndarray, previous: np.ndarray | None, dt: float) -> np.ndarray:
        """Clamp to the servo range, and each position servo to what it can travel in dt
        from the last command (its no-load speed, seed 003 Table 1: 5.00 rad/s)."""
        out = np.nan_to_num(command, nan=0.0)
        if previous is not None and dt > 0:
            step = self.hand.servo_speed * dt
            out = np.where(self.slewed, np.clip(out, previous - step, previous + step), out)
        return np.clip(out, self.lower, self.upper)
