"""Which backend this process uses: HAND_RMW=rclpy|dds, else rclpy if it imports."""

from __future__ import annotations

import importlib.util
import os


def select_backend() -> str:
    choice = os.environ.get("HAND_RMW", "").strip().lower()
    if choice in ("rclpy", "dds"):
        return choice
    if choice:
        raise ValueError(f"HAND_RMW must be 'rclpy' or 'dds', got '{choice}'")
    return "rclpy" if importlib.util.find_spec("rclpy") is not None else "dds"


BACKEND = select_backend()
