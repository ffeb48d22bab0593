"""Which backend this process uses: HAND_RMW=rclpy|dds, else rclpy if it imports."""

from __future__ import annotations

import importlib.util
import os
import sys


class BackendError(RuntimeError):
    """HAND_RMW names a backend that cannot be used here."""


def select_backend() -> str:
    choice = os.environ.get("HAND_RMW", "").strip().lower()
    has_rclpy = importlib.util.find_spec("rclpy") is not None
    if choice == "rclpy" and not has_rclpy:
        raise BackendError("HAND_RMW=rclpy but rclpy cannot be imported: source a ROS 2 "
                           "Jazzy setup.bash first, or unset HAND_RMW to use the dds backend")
    if choice in ("rclpy", "dds"):
        return choice
    if choice:
        raise BackendError(f"HAND_RMW must be 'rclpy' or 'dds', got '{choice}'")
    return "rclpy" if has_rclpy else "dds"


try:
    BACKEND = select_backend()
except BackendError as exc:  # a setting of the environment: one line, not a traceback
    print(f"hand_runtime: error: {exc}", file=sys.stderr)
    raise SystemExit(2) from None
