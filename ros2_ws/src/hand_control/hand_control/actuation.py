"""Actuator side, seed 003_9124894946db046b eq. (3) and (4): joint-side tendon tension ->
motor-side tension (capstan friction over the pulleys) -> drum angle through the series
spring, clamped to the servo range and slew rate."""

from __future__ import annotations

import numpy as np

from hand_description import HandModel


class ActuatorMap:
    """Drum angles for wanted tensions, and direct servo angles for the wrist joints.

    Capstan, eq. (4): a tendon sliding over its pulleys (total wrap alpha, friction mu)
    loses a factor e^(mu alpha) between motor and joint, so the motor side must pull
    f e^(+mu alpha) while the cable is pulled in and only f e^(-mu alpha) while it pays
    out. The direction is the sign of the wanted tendon speed P^T q'_d (rate of delta_h),
    blended smoothly over `slide_speed` so a resting tendon gets the mean (factor 1).

    alpha is where the cable slides (HandModel.sliding_wrap: the guides and joints it
    crosses; the driving pulley it is wound on does not slide), evaluated every update.
    """

    def __init__(self, hand: HandModel, servo_lag: float = 0.0, slide_speed: float = 5e-3,
                 compensate_friction: bool = True) -> None:
        self.hand = hand
        self.mu = hand.pulley_friction
        self.servo_lag = float(servo_lag)
        self.slide_speed = float(slide_speed)
        n_t = hand.n_tendons
        self.tendon_servo = np.arange(n_t)  # tendon i is pulled by servo i (hand_description)
        self.lower, self.upper = hand.ctrl_range[:, 0].copy(), hand.ctrl_range[:, 1].copy()
        # direct servos: the remaining actuators, one per joint named "<joint>_servo"
        self.direct_servo, self.direct_joint = [], []
        for s, name in enumerate(hand.servo_names):
            joint = name.removesuffix("_servo")
            if s >= n_t and joint in hand.joint_names:
                self.direct_servo.append(s)
                self.direct_joint.append(hand.joint_names.index(joint))
        self.direct_servo = np.array(self.direct_servo, dtype=int)
        self.direct_joint = np.array(self.direct_joint, dtype=int)
        # the model's constant tendon friction (MJCF frictionloss, N), also overcome
        model = hand.make_model()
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
        """Drum angle, rad, that stretches the series spring to `motor_tension` at q
        (HandModel.drum_angle_for_tension), led by servo_lag * drum_rate to make up for the
        position servo's ramp lag."""
        theta = self.hand.drum_angle_for_tension(motor_tension, q)
        if drum_rate is not None and self.servo_lag:
            theta = theta + self.servo_lag * np.nan_to_num(drum_rate)
        return theta

    def limit(self, command: np.ndarray, previous: np.ndarray | None, dt: float) -> np.ndarray:
        """Clamp to the servo range, and to what the servo can travel in dt from the last
        command (its no-load speed, seed 003 Table 1: 5.00 rad/s)."""
        out = np.nan_to_num(command, nan=0.0)
        if previous is not None and dt > 0:
            step = self.hand.servo_speed * dt
            out = np.clip(out, previous - step, previous + step)
        return np.clip(out, self.lower, self.upper)
