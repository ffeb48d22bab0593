"""hand_servo_emulator: the servo bus hardware (forearm gateway, 23 Futaba servos) emulated, with hand_sim's MuJoCo hand behind it."""
